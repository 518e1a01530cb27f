//! Triangle meshes of scene objects (piers, hulls, moorings), read from glTF
//! 2.0 (`.glb`, or `.gltf` with its buffers), placed in the scene and put in
//! a BVH for ray queries.
//!
//! # Coordinates
//!
//! glTF is y-up, right-handed, in metres. Shoal is z-up (x east, y north,
//! z = 0 the mean water surface). A glTF point `(x, y, z)` becomes the Shoal
//! point `(x, −z, y)`: a +90° rotation about x, so handedness and triangle
//! winding are kept. glTF's "forward" (+z) becomes south (−y); a model made
//! in Blender (z-up, exported with its default "+Y up" conversion) comes back
//! with Blender's own axes. Then the object's [`Placement`] scales it, turns
//! it about the vertical and moves it.
//!
//! # What is read
//!
//! Every triangle primitive (`TRIANGLES`, `TRIANGLE_STRIP`, `TRIANGLE_FAN`;
//! indexed or not) of every mesh reachable from the default scene (the first
//! scene, or every root node, when the file names none), with the node
//! transforms composed down the hierarchy in f64. Point and line primitives
//! are skipped (they have no surface). Buffers come from the GLB `BIN` chunk,
//! from `data:` URIs (base64), or from files relative to the glTF file.
//! Not read: sparse accessors, quantized or compressed positions
//! (`KHR_mesh_quantization`, Draco, meshopt — reported as unsupported),
//! morph targets and skins (the rest pose is used), materials (the scene's
//! `material =` applies to the whole object).

use super::bvh::{Bvh, Ray};
use glam::{DMat4, DQuat, DVec3};
use std::path::{Path, PathBuf};

/// Most triangles one object may have (72 bytes each: ~720 MB at the cap).
/// Guards against files whose accessors claim absurd counts.
pub const MAX_TRIANGLES: usize = 10_000_000;

/// Deepest node hierarchy followed; deeper (or cyclic) ones are an error.
const MAX_NODE_DEPTH: usize = 64;

/// Where an object's mesh goes in the scene, applied after the glTF → Shoal
/// axis change: scale about the model origin, then turn about the vertical,
/// then move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Where the model's origin lands, m (Shoal coordinates, z up).
    pub position: DVec3,
    /// Uniform scale factor, > 0 (glTF units are metres already).
    pub scale: f64,
    /// Turn about the vertical (z) axis, degrees, counterclockwise seen from
    /// above (east towards north).
    pub rotate_z_deg: f64,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            position: DVec3::ZERO,
            scale: 1.0,
            rotate_z_deg: 0.0,
        }
    }
}

impl From<&crate::scene::ir::Placement> for Placement {
    fn from(p: &crate::scene::ir::Placement) -> Self {
        Placement {
            position: DVec3::from_array(p.position_m),
            scale: p.scale,
            rotate_z_deg: p.rotate_z_deg,
        }
    }
}

impl Placement {
    /// The placement as a matrix acting on Shoal-axis model coordinates.
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_translation(self.position)
            * DMat4::from_rotation_z(self.rotate_z_deg.to_radians())
            * DMat4::from_scale(DVec3::splat(self.scale))
    }

    fn check(&self) -> Result<(), MeshError> {
        if !(self.scale > 0.0 && self.scale.is_finite()) {
            return Err(MeshError::Placement(format!(
                "the scale must be finite and > 0, found {}",
                self.scale
            )));
        }
        if !self.position.is_finite() || !self.rotate_z_deg.is_finite() {
            return Err(MeshError::Placement(
                "the position and rotation must be finite".into(),
            ));
        }
        Ok(())
    }
}

/// The glTF (y-up) → Shoal (z-up) axis change: `(x, y, z) ↦ (x, −z, y)`.
pub fn gltf_to_shoal(p: DVec3) -> DVec3 {
    DVec3::new(p.x, -p.z, p.y)
}

/// [`gltf_to_shoal`] as a matrix (a proper rotation: +90° about x).
pub fn gltf_to_shoal_matrix() -> DMat4 {
    DMat4::from_cols(
        glam::DVec4::new(1.0, 0.0, 0.0, 0.0),
        glam::DVec4::new(0.0, 0.0, 1.0, 0.0),
        glam::DVec4::new(0.0, -1.0, 0.0, 0.0),
        glam::DVec4::new(0.0, 0.0, 0.0, 1.0),
    )
}

/// Why a mesh could not be loaded. Each variant is a user mistake the
/// compiler turns into a diagnostic on the path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The glTF/GLB file itself could not be read.
    #[error("cannot read {}: {error}", path.display())]
    Read { path: PathBuf, error: String },
    /// A buffer the file refers to could not be read.
    #[error("cannot read buffer `{uri}` ({}): {error}", path.display())]
    Buffer {
        uri: String,
        path: PathBuf,
        error: String,
    },
    /// Not glTF, or glTF that breaks the specification.
    #[error("{0}")]
    Format(String),
    /// Valid glTF that uses something Shoal does not read.
    #[error("{0}")]
    Unsupported(String),
    /// Nothing with a surface in the default scene.
    #[error("{0}")]
    NoTriangles(String),
    /// A vertex (after the node transforms and placement) is NaN or infinite.
    #[error("{0}")]
    NonFinite(String),
    /// The placement itself is invalid.
    #[error("{0}")]
    Placement(String),
}

/// Reads a file's bytes (the main glTF file and its buffers): the file
/// system for [`Mesh::load`], the host's resolver for the compiler.
pub type ReadBytes<'a> = dyn Fn(&Path) -> Result<Vec<u8>, String> + 'a;

/// Runs `f` with a reader that passes `read` through and keeps every file
/// it returned, in order: what a mesh was built from, for the scene graph
/// to carry and hash (`ir::MeshBytes`).
pub fn recording<T>(
    read: &ReadBytes,
    f: impl FnOnce(&ReadBytes) -> T,
) -> (T, Vec<(PathBuf, Vec<u8>)>) {
    let files = std::cell::RefCell::new(Vec::new());
    let keep = |p: &Path| {
        let b = read(p)?;
        files.borrow_mut().push((p.to_path_buf(), b.clone()));
        Ok(b)
    };
    let out = f(&keep);
    (out, files.into_inner())
}

/// A triangle mesh in scene coordinates with its BVH.
#[derive(Clone)]
pub struct Mesh {
    /// Triangles in BVH leaf order.
    tris: Vec<[DVec3; 3]>,
    bvh: Bvh,
    lo: DVec3,
    hi: DVec3,
    area: f64,
}

impl std::fmt::Debug for Mesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mesh")
            .field("triangles", &self.tris.len())
            .field("bvh_nodes", &self.bvh.node_count())
            .field("bounds", &(self.lo, self.hi))
            .field("area", &self.area)
            .finish()
    }
}

/// Why a triangle list was refused (kept apart so the loader can report it
/// with the right [`MeshError`]).
enum BuildError {
    NonFinite(usize),
    Empty,
    TooMany(usize),
}

/// Checks a triangle list and drops zero-area triangles (no ray can hit
/// them, and they would only bloat the BVH).
fn clean(mut tris: Vec<[DVec3; 3]>) -> Result<Vec<[DVec3; 3]>, BuildError> {
    if tris.len() > MAX_TRIANGLES {
        return Err(BuildError::TooMany(tris.len()));
    }
    if let Some(i) = tris.iter().position(|t| t.iter().any(|v| !v.is_finite())) {
        return Err(BuildError::NonFinite(i));
    }
    tris.retain(|t| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        n != DVec3::ZERO && n.is_finite()
    });
    if tris.is_empty() {
        return Err(BuildError::Empty);
    }
    Ok(tris)
}

fn bounds_of(tris: &[[DVec3; 3]]) -> (DVec3, DVec3) {
    tris.iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), t| {
            (
                lo.min(t[0]).min(t[1]).min(t[2]),
                hi.max(t[0]).max(t[1]).max(t[2]),
            )
        })
}

/// What [`Mesh::scan_with`] learns about a mesh file without building its
/// BVH: enough for the compiler to check it and report on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshSummary {
    /// Non-degenerate triangles.
    pub triangles: usize,
    /// Axis-aligned bounds in the scene, m.
    pub bounds: (DVec3, DVec3),
}

impl Mesh {
    /// A mesh from triangles already in scene coordinates. Zero-area
    /// triangles are dropped (no ray can hit them); an empty result, a
    /// non-finite vertex or more than [`MAX_TRIANGLES`] is an error.
    pub fn from_triangles(tris: Vec<[DVec3; 3]>) -> Result<Mesh, String> {
        clean(tris).map(Self::build).map_err(|e| match e {
            BuildError::NonFinite(i) => format!("triangle {i} has a non-finite vertex"),
            BuildError::Empty => "no triangle with a non-zero area".to_string(),
            BuildError::TooMany(n) => format!("{n} triangles (at most {MAX_TRIANGLES})"),
        })
    }

    /// Builds the BVH over checked triangles.
    fn build(mut tris: Vec<[DVec3; 3]>) -> Mesh {
        let bvh = Bvh::build(&mut tris);
        let (lo, hi) = bounds_of(&tris);
        let area = tris
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum();
        Mesh {
            tris,
            bvh,
            lo,
            hi,
            area,
        }
    }

    /// Loads a `.glb` or `.gltf` file (buffers relative to it) from the file
    /// system and places it in the scene.
    pub fn load(path: &Path, placement: &Placement) -> Result<Mesh, MeshError> {
        Self::load_with(path, placement, &fs_read)
    }

    /// [`Mesh::load`] with the bytes of the file and of its external buffers
    /// supplied by `read` (e.g. a host's file resolver).
    pub fn load_with(
        path: &Path,
        placement: &Placement,
        read: &ReadBytes,
    ) -> Result<Mesh, MeshError> {
        Ok(Self::build(placed_triangles(path, placement, read)?))
    }

    /// Reads, checks and places a mesh file exactly as [`Mesh::load_with`]
    /// does, but builds no BVH: the compiler's check, cheap enough to run on
    /// every compile (and every save in watch mode).
    pub fn scan_with(
        path: &Path,
        placement: &Placement,
        read: &ReadBytes,
    ) -> Result<MeshSummary, MeshError> {
        let tris = placed_triangles(path, placement, read)?;
        Ok(MeshSummary {
            triangles: tris.len(),
            bounds: bounds_of(&tris),
        })
    }

    /// Smallest ray parameter counted as a hit from `origin` (for a unit
    /// `dir`: 1 nm plus 10⁻¹² of the origin's largest coordinate). It
    /// rejects the surface a ray just left: a hit point carries a rounding
    /// error of a few 10⁻¹⁶ of its coordinates, so this margin holds down to
    /// grazing angles of ~10⁻³ rad, also in UTM-sized coordinates (5 µm at
    /// 5 000 km). Rays leaving a surface at shallower angles should start
    /// slightly off it along the faced normal.
    pub fn t_min(origin: DVec3) -> f64 {
        1e-9 + 1e-12 * origin.abs().max_element()
    }

    /// The nearest hit with `t` in `(Mesh::t_min(origin), t_max)`: its `t`
    /// (in units of `|dir|`; metres for a unit `dir`) and the unit geometric
    /// normal, not yet faced (it follows the triangle's counterclockwise
    /// winding: outward for a well-formed closed glTF mesh; use
    /// [`super::facing`] for the side the ray came from). `dir` must be
    /// finite and non-zero.
    pub fn intersect(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<(f64, DVec3)> {
        if dir == DVec3::ZERO || !dir.is_finite() || !origin.is_finite() {
            return None;
        }
        let ray = Ray::new(origin, dir);
        let (t, i) = self
            .bvh
            .traverse(&self.tris, &ray, Self::t_min(origin), t_max, false)?;
        Some((t, self.normal(i as usize)))
    }

    /// Whether anything lies within `(Mesh::t_min(origin), t_max)` along the
    /// ray (a shadow or visibility test: stops at the first hit found).
    pub fn any_hit(&self, origin: DVec3, dir: DVec3, t_max: f64) -> bool {
        if dir == DVec3::ZERO || !dir.is_finite() || !origin.is_finite() {
            return false;
        }
        let ray = Ray::new(origin, dir);
        self.bvh
            .traverse(&self.tris, &ray, Self::t_min(origin), t_max, true)
            .is_some()
    }

    /// Unit geometric normal of triangle `i` (counterclockwise winding).
    pub fn normal(&self, i: usize) -> DVec3 {
        let t = &self.tris[i];
        (t[1] - t[0]).cross(t[2] - t[0]).normalize()
    }

    /// Axis-aligned bounds `(min, max)`, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        (self.lo, self.hi)
    }

    /// Number of (non-degenerate) triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Total surface area, m² (for sampling points on the object by area).
    pub fn area(&self) -> f64 {
        self.area
    }

    /// The triangles, in scene coordinates (in BVH order, not file order).
    pub fn triangles(&self) -> &[[DVec3; 3]] {
        &self.tris
    }
}

fn fs_read(p: &Path) -> Result<Vec<u8>, String> {
    crate::files::read_bytes(p, crate::files::MAX_INPUT_BYTES)
}

/// The checked, non-degenerate triangles of a mesh file in the scene.
fn placed_triangles(
    path: &Path,
    placement: &Placement,
    read: &ReadBytes,
) -> Result<Vec<[DVec3; 3]>, MeshError> {
    placement.check()?;
    let bytes = read(path).map_err(|error| MeshError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let to_scene = placement.matrix() * gltf_to_shoal_matrix();
    let tris = gltf_triangles(&bytes, dir, read, to_scene)?;
    clean(tris).map_err(|e| match e {
        BuildError::NonFinite(_) => MeshError::NonFinite(
            "a vertex is not finite after the node transforms and placement".into(),
        ),
        BuildError::Empty => MeshError::NoTriangles(
            "every triangle has zero area (the positions are degenerate)".into(),
        ),
        BuildError::TooMany(n) => MeshError::Unsupported(format!(
            "{n} triangles: more than Shoal's limit of {MAX_TRIANGLES} per object"
        )),
    })
}

// ---------------------------------------------------------------- glTF reading
//
// Read from the raw JSON document (`gltf::json::Root`) with a checked
// look-up for every index, not through the `gltf` crate's wrapper API or its
// validator: both index arrays unchecked and panic on a corrupt file (found
// by the byte-flip test below), and a compiler must answer a bad file with a
// diagnostic.

use gltf::json;

fn format_err(msg: impl Into<String>) -> MeshError {
    MeshError::Format(msg.into())
}

/// Element `i` of a document array, or a format error naming it.
fn get<'d, T>(v: &'d [T], i: usize, what: &str) -> Result<&'d T, MeshError> {
    v.get(i).ok_or_else(|| {
        format_err(format!(
            "{what} {i} does not exist (the file has {})",
            v.len()
        ))
    })
}

/// Extensions that change how positions or buffers are stored: a file that
/// requires one cannot be read correctly without it.
fn check_required_extensions(doc: &json::Root) -> Result<(), MeshError> {
    if let Some(ext) = doc.extensions_required.first() {
        return Err(MeshError::Unsupported(format!(
            "the file requires the glTF extension `{ext}`, which Shoal does not read{}",
            if ext.contains("draco") || ext.contains("meshopt") || ext.contains("quantization") {
                " (re-export without mesh compression or quantization)"
            } else {
                ""
            }
        )));
    }
    Ok(())
}

/// Parses glTF JSON or GLB bytes: the document and the GLB binary chunk.
/// The GLB header is checked first (the `gltf` crate underflows on a
/// declared length below 12).
fn parse(bytes: &[u8]) -> Result<(json::Root, Option<Vec<u8>>), MeshError> {
    let (root, blob) = if bytes.starts_with(b"glTF") {
        if bytes.len() < 12 {
            return Err(format_err("truncated GLB header"));
        }
        let version = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        if version != 2 {
            return Err(MeshError::Unsupported(format!(
                "GLB version {version}: Shoal reads glTF 2.0"
            )));
        }
        if length < 20 || length > bytes.len() {
            return Err(format_err(format!(
                "the GLB header says {length} bytes but the file has {}: truncated or corrupt",
                bytes.len()
            )));
        }
        let glb = gltf::binary::Glb::from_slice(bytes)
            .map_err(|e| format_err(format!("corrupt GLB: {e}")))?;
        let root = json::Root::from_slice(&glb.json)
            .map_err(|e| format_err(format!("the GLB's JSON chunk is not glTF: {e}")))?;
        (root, glb.bin.map(|b| b.into_owned()))
    } else {
        let text = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
        if text.iter().find(|b| !b.is_ascii_whitespace()) != Some(&b'{') {
            return Err(format_err(
                "not a glTF file: neither GLB (starts with `glTF`) nor glTF JSON",
            ));
        }
        let root = json::Root::from_slice(text)
            .map_err(|e| format_err(format!("not valid glTF JSON: {e}")))?;
        (root, None)
    };
    if !root.asset.version.starts_with("2.") {
        return Err(MeshError::Unsupported(format!(
            "glTF version {}: Shoal reads glTF 2.0",
            root.asset.version
        )));
    }
    check_required_extensions(&root)?;
    Ok((root, blob))
}

/// Decodes standard or URL-safe base64 (padding optional, whitespace
/// ignored).
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            c if c.is_ascii_whitespace() => continue,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Decodes `%XX` escapes in a relative URI.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && b[i + 1].is_ascii_hexdigit()
            && b[i + 2].is_ascii_hexdigit()
        {
            let hex = |c: u8| (c as char).to_digit(16).unwrap_or(0) as u8;
            out.push(hex(b[i + 1]) * 16 + hex(b[i + 2]));
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The bytes of buffer `i`: from the GLB binary chunk, a base64 `data:`
/// URI, or a file beside the glTF file.
fn load_buffer(
    root: &json::Root,
    i: usize,
    blob: &Option<Vec<u8>>,
    dir: &Path,
    read: &ReadBytes,
) -> Result<Vec<u8>, MeshError> {
    let buf = get(&root.buffers, i, "buffer")?;
    let data = match buf.uri.as_deref() {
        None => blob.clone().ok_or_else(|| {
            format_err(format!(
                "buffer {i} refers to the GLB binary chunk, but the file has none"
            ))
        })?,
        Some(uri) => {
            if let Some(rest) = uri.strip_prefix("data:") {
                let (_, b64) = rest.split_once(";base64,").ok_or_else(|| {
                    MeshError::Unsupported(format!("buffer {i}: only base64 `data:` URIs are read"))
                })?;
                base64_decode(b64)
                    .ok_or_else(|| format_err(format!("buffer {i}: invalid base64 data")))?
            } else if uri.contains("://") {
                return Err(MeshError::Unsupported(format!(
                    "buffer `{uri}` is a URL; Shoal reads buffers from files beside the glTF"
                )));
            } else {
                let path = dir.join(percent_decode(uri));
                read(&path).map_err(|error| MeshError::Buffer {
                    uri: uri.to_string(),
                    path: path.clone(),
                    error,
                })?
            }
        }
    };
    let declared = buf.byte_length.0;
    if (data.len() as u64) < declared {
        return Err(format_err(format!(
            "buffer {i} holds {} bytes but the file declares {declared}",
            data.len()
        )));
    }
    Ok(data)
}

/// Buffers, loaded on first use (a `.gltf` may list buffers only its
/// animations or images use).
struct Buffers<'a> {
    root: &'a json::Root,
    blob: Option<Vec<u8>>,
    dir: &'a Path,
    read: &'a ReadBytes<'a>,
    loaded: Vec<Option<Vec<u8>>>,
}

impl Buffers<'_> {
    fn get(&mut self, i: usize) -> Result<&[u8], MeshError> {
        get(&self.root.buffers, i, "buffer")?;
        if self.loaded[i].is_none() {
            self.loaded[i] = Some(load_buffer(self.root, i, &self.blob, self.dir, self.read)?);
        }
        Ok(self.loaded[i].as_deref().unwrap_or(&[]))
    }

    /// The bytes of accessor `ai`'s elements of `elem` bytes each, as
    /// `(data, stride, count)`, with every element in bounds (checked
    /// arithmetic throughout).
    fn accessor(
        &mut self,
        ai: usize,
        elem: usize,
        what: &str,
    ) -> Result<(&[u8], usize, usize), MeshError> {
        let acc = get(&self.root.accessors, ai, "accessor")?;
        if acc.sparse.is_some() {
            return Err(MeshError::Unsupported(format!(
                "{what} uses a sparse accessor, which Shoal does not read"
            )));
        }
        let vi = acc.buffer_view.ok_or_else(|| {
            MeshError::Unsupported(format!(
                "{what}: accessor {ai} has no buffer view (no data)"
            ))
        })?;
        let view = get(&self.root.buffer_views, vi.value(), "buffer view")?;
        let bad = || {
            format_err(format!(
                "{what}: accessor {ai} reaches past the end of its data"
            ))
        };
        let to_usize = |x: u64| usize::try_from(x).map_err(|_| bad());
        let view_off = to_usize(view.byte_offset.map_or(0, |o| o.0))?;
        let view_len = to_usize(view.byte_length.0)?;
        let acc_off = to_usize(acc.byte_offset.map_or(0, |o| o.0))?;
        let count = to_usize(acc.count.0)?;
        let stride = view
            .byte_stride
            .map_or(elem, |s| if s.0 == 0 { elem } else { s.0 });
        if stride < elem {
            return Err(format_err(format!(
                "{what}: byte stride {stride} is smaller than an element ({elem} bytes)"
            )));
        }
        let buf = self.get(view.buffer.value())?;
        let view_end = view_off.checked_add(view_len).ok_or_else(bad)?;
        let view_data = buf.get(view_off..view_end).ok_or_else(bad)?;
        if count == 0 {
            return Ok((&[], stride, 0));
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(acc_off))
            .ok_or_else(bad)?;
        let data = view_data.get(acc_off..end).ok_or_else(bad)?;
        Ok((data, stride, count))
    }

    fn positions(&mut self, ai: usize, what: &str) -> Result<Vec<DVec3>, MeshError> {
        use json::accessor::{ComponentType, Type};
        use json::validation::Checked::Valid;
        let acc = get(&self.root.accessors, ai, "accessor")?;
        let ok = matches!(
            acc.component_type,
            Valid(json::accessor::GenericComponentType(ComponentType::F32))
        ) && matches!(acc.type_, Valid(Type::Vec3));
        if !ok {
            return Err(MeshError::Unsupported(format!(
                "{what}: POSITION is not float VEC3 (quantized positions are not read)"
            )));
        }
        let (data, stride, count) = self.accessor(ai, 12, what)?;
        if count > 3 * MAX_TRIANGLES {
            return Err(MeshError::Unsupported(format!("{what}: {count} vertices")));
        }
        let f =
            |o: usize| f32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]) as f64;
        Ok((0..count)
            .map(|i| {
                let o = i * stride;
                DVec3::new(f(o), f(o + 4), f(o + 8))
            })
            .collect())
    }

    fn indices(&mut self, ai: usize, what: &str) -> Result<Vec<u32>, MeshError> {
        use json::accessor::{ComponentType, Type};
        use json::validation::Checked::Valid;
        let acc = get(&self.root.accessors, ai, "accessor")?;
        let size = match (acc.component_type, acc.type_) {
            (Valid(json::accessor::GenericComponentType(t)), Valid(Type::Scalar)) => match t {
                ComponentType::U8 => 1,
                ComponentType::U16 => 2,
                ComponentType::U32 => 4,
                _ => 0,
            },
            _ => 0,
        };
        if size == 0 {
            return Err(format_err(format!(
                "{what}: indices must be unsigned integer scalars"
            )));
        }
        let (data, stride, count) = self.accessor(ai, size, what)?;
        if count > 3 * MAX_TRIANGLES {
            return Err(MeshError::Unsupported(format!("{what}: {count} indices")));
        }
        Ok((0..count)
            .map(|i| {
                let o = i * stride;
                match size {
                    1 => data[o] as u32,
                    2 => u16::from_le_bytes([data[o], data[o + 1]]) as u32,
                    _ => u32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]),
                }
            })
            .collect())
    }
}

/// Vertex-index triples of a primitive's draw sequence `seq`, in
/// counterclockwise order (glTF 2.0 §3.7.2.1 for strips and fans).
fn triangle_list(mode: json::mesh::Mode, seq: &[u32]) -> Vec<[u32; 3]> {
    use json::mesh::Mode;
    let n = seq.len();
    match mode {
        Mode::Triangles => seq.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip if n >= 3 => (0..n - 2)
            .map(|i| {
                if i % 2 == 0 {
                    [seq[i], seq[i + 1], seq[i + 2]]
                } else {
                    [seq[i + 1], seq[i], seq[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan if n >= 3 => (1..n - 1).map(|i| [seq[i], seq[i + 1], seq[0]]).collect(),
        _ => Vec::new(),
    }
}

/// The local transform of a node, composed in f64: its `matrix`, or
/// `T · R · S` from its translation, rotation and scale.
fn node_matrix(node: &json::Node) -> DMat4 {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from));
    }
    let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
    let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
    let r = node
        .rotation
        .map_or([0.0, 0.0, 0.0, 1.0], |q| q.0)
        .map(f64::from);
    DMat4::from_scale_rotation_translation(
        DVec3::from_array(s),
        DQuat::from_array(r).normalize(),
        DVec3::from_array(t),
    )
}

struct Collect<'a> {
    root: &'a json::Root,
    buffers: Buffers<'a>,
    tris: Vec<[DVec3; 3]>,
    non_surface: usize,
    visits: usize,
}

impl Collect<'_> {
    fn node(&mut self, ni: usize, parent: DMat4, depth: usize) -> Result<(), MeshError> {
        if depth > MAX_NODE_DEPTH {
            return Err(format_err(format!(
                "the node hierarchy is deeper than {MAX_NODE_DEPTH} (or cyclic)"
            )));
        }
        self.visits += 1;
        if self.visits > 1_000_000 {
            return Err(format_err("more than 1 000 000 node instances"));
        }
        let root = self.root;
        let node = get(&root.nodes, ni, "node")?;
        let m = parent * node_matrix(node);
        if let Some(mi) = node.mesh {
            self.mesh(mi.value(), node, ni, m)?;
        }
        for c in node.children.iter().flatten() {
            self.node(c.value(), m, depth + 1)?;
        }
        Ok(())
    }

    fn mesh(&mut self, mi: usize, node: &json::Node, ni: usize, m: DMat4) -> Result<(), MeshError> {
        use json::mesh::{Mode, Semantic};
        use json::validation::Checked::Valid;
        let root = self.root;
        let mesh = get(&root.meshes, mi, "mesh")?;
        // A mirroring transform reverses the winding (glTF 2.0 §3.5.2):
        // swap two vertices so normals stay outward.
        let flip = m.determinant() < 0.0;
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let what = format!(
                "mesh {mi} (`{}`) primitive {pi} in node {ni} (`{}`)",
                mesh.name.as_deref().unwrap_or(""),
                node.name.as_deref().unwrap_or("")
            );
            let mode = match prim.mode {
                Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => m,
                Valid(_) => {
                    self.non_surface += 1;
                    continue;
                }
                _ => return Err(format_err(format!("{what}: unknown primitive mode"))),
            };
            let Some(pos) = prim.attributes.get(&Valid(Semantic::Positions)) else {
                return Err(format_err(format!("{what} has no POSITION attribute")));
            };
            let verts = self.buffers.positions(pos.value(), &what)?;
            if let Some(i) = verts.iter().position(|v| !v.is_finite()) {
                return Err(MeshError::NonFinite(format!(
                    "{what}: vertex {i} is {}",
                    verts[i]
                )));
            }
            let seq: Vec<u32> = match prim.indices {
                Some(ia) => self.buffers.indices(ia.value(), &what)?,
                None => (0..verts.len() as u32).collect(),
            };
            let list = triangle_list(mode, &seq);
            if self.tris.len() + list.len() > MAX_TRIANGLES {
                return Err(MeshError::Unsupported(format!(
                    "more than Shoal's limit of {MAX_TRIANGLES} triangles per object"
                )));
            }
            // Transform each vertex once, so vertices shared by triangles stay
            // bit-identical (the watertight test relies on it).
            let placed: Vec<DVec3> = verts.iter().map(|v| m.transform_point3(*v)).collect();
            self.tris.reserve(list.len());
            for [a, b, c] in list {
                let v = |k: u32| {
                    placed.get(k as usize).copied().ok_or_else(|| {
                        format_err(format!(
                            "{what}: index {k} but only {} vertices",
                            placed.len()
                        ))
                    })
                };
                let (a, b, c) = (v(a)?, v(b)?, v(c)?);
                self.tris.push(if flip { [a, c, b] } else { [a, b, c] });
            }
        }
        Ok(())
    }
}

/// All triangles of the default scene of a glTF/GLB file, mapped to the
/// scene by `to_scene` (placement × axis change) after each node's transform.
fn gltf_triangles(
    bytes: &[u8],
    dir: &Path,
    read: &ReadBytes,
    to_scene: DMat4,
) -> Result<Vec<[DVec3; 3]>, MeshError> {
    let (root, blob) = parse(bytes)?;
    let roots: Vec<usize> = match root
        .scene
        .map(|s| s.value())
        .or((!root.scenes.is_empty()).then_some(0))
    {
        Some(si) => get(&root.scenes, si, "scene")?
            .nodes
            .iter()
            .map(|n| n.value())
            .collect(),
        None => {
            // No scene: every node that is nobody's child.
            let mut child = vec![false; root.nodes.len()];
            for n in &root.nodes {
                for c in n.children.iter().flatten() {
                    if let Some(x) = child.get_mut(c.value()) {
                        *x = true;
                    }
                }
            }
            (0..root.nodes.len()).filter(|&i| !child[i]).collect()
        }
    };
    let mut c = Collect {
        root: &root,
        buffers: Buffers {
            root: &root,
            blob,
            dir,
            read,
            loaded: vec![None; root.buffers.len()],
        },
        tris: Vec::new(),
        non_surface: 0,
        visits: 0,
    };
    for n in roots {
        c.node(n, to_scene, 0)?;
    }
    if c.tris.is_empty() {
        return Err(MeshError::NoTriangles(if c.non_surface > 0 {
            format!(
                "its {} primitive(s) are points or lines, which have no surface",
                c.non_surface
            )
        } else if root.meshes.is_empty() {
            "the file has no meshes".into()
        } else {
            "no mesh is reachable from the default scene's nodes".into()
        }));
    }
    Ok(c.tris)
}

#[cfg(test)]
mod tests {
    use super::super::glb_writer::{self, GltfBuilder, NodeTransform};
    use super::*;
    use crate::render::rng::Rng;

    /// The 12 triangles of the box `[lo, hi]`, counterclockwise from outside.
    fn cube(lo: DVec3, hi: DVec3) -> Vec<[DVec3; 3]> {
        let (p, idx) = glb_writer::box_mesh(
            lo.to_array().map(|x| x as f32),
            hi.to_array().map(|x| x as f32),
        );
        let v: Vec<DVec3> = p
            .iter()
            .map(|a| DVec3::from_array(a.map(f64::from)))
            .collect();
        idx.chunks(3)
            .map(|c| [v[c[0] as usize], v[c[1] as usize], v[c[2] as usize]])
            .collect()
    }

    fn random_dir(rng: &mut Rng) -> DVec3 {
        let [u, v] = rng.next_2d();
        let z = 2.0 * u - 1.0;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * v;
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    fn brute(tris: &[[DVec3; 3]], o: DVec3, d: DVec3, t_max: f64) -> Option<f64> {
        let ray = Ray::new(o, d);
        tris.iter()
            .filter_map(|t| ray.triangle(t, Mesh::t_min(o), t_max))
            .min_by(f64::total_cmp)
    }

    #[test]
    fn cube_hits_from_outside() {
        let m = Mesh::from_triangles(cube(DVec3::splat(-1.0), DVec3::splat(1.0))).unwrap();
        assert_eq!(m.triangle_count(), 12);
        assert!((m.area() - 24.0).abs() < 1e-12);
        assert_eq!(m.bounds(), (DVec3::splat(-1.0), DVec3::splat(1.0)));
        for (o, d, n) in [
            (DVec3::new(5.0, 0.3, 0.2), DVec3::NEG_X, DVec3::X),
            (DVec3::new(-5.0, 0.3, 0.2), DVec3::X, DVec3::NEG_X),
            (DVec3::new(0.1, 7.0, -0.4), DVec3::NEG_Y, DVec3::Y),
            (DVec3::new(0.1, -7.0, -0.4), DVec3::Y, DVec3::NEG_Y),
            (DVec3::new(0.5, 0.5, 3.0), DVec3::NEG_Z, DVec3::Z),
            (DVec3::new(0.5, 0.5, -3.0), DVec3::Z, DVec3::NEG_Z),
        ] {
            let (t, normal) = m.intersect(o, d, f64::INFINITY).unwrap();
            let along = o.dot(-d) - 1.0;
            assert!(
                (t - along).abs() < 1e-12,
                "{o} {d}: t {t}, expected {along}"
            );
            assert!((normal - n).length() < 1e-12, "{normal} vs {n}");
            assert!(m.any_hit(o, d, f64::INFINITY));
            // t_max before the face: no hit.
            assert!(m.intersect(o, d, along * 0.999).is_none());
            assert!(!m.any_hit(o, d, along * 0.999));
        }
        // Through the diagonal edge of a face's two triangles and through a corner.
        let (t, _) = m
            .intersect(DVec3::new(0.25, 0.25, 5.0), DVec3::NEG_Z, f64::INFINITY)
            .unwrap();
        assert!((t - 4.0).abs() < 1e-12);
        let d = DVec3::splat(-1.0).normalize();
        let (t, _) = m.intersect(DVec3::splat(3.0), d, f64::INFINITY).unwrap();
        assert!((t - 2.0 * 3f64.sqrt()).abs() < 1e-9);
        // Rays leaving a hit point do not hit the surface they start on:
        // outward (the cube is convex) nothing, inward the opposite side.
        let mut rng = Rng::new(1, 1);
        for _ in 0..1000 {
            let o = DVec3::new(rng.next_f64() * 1.8 - 0.9, rng.next_f64() * 1.8 - 0.9, 4.0);
            let (t, _) = m.intersect(o, DVec3::NEG_Z, f64::INFINITY).unwrap();
            let p = o + DVec3::NEG_Z * t;
            let mut d = random_dir(&mut rng);
            d.z = d.z.abs().max(1e-3);
            let d = d.normalize();
            assert!(
                m.intersect(p, d, f64::INFINITY).is_none(),
                "self-hit from {p} along {d}"
            );
            let (t2, n2) = m.intersect(p, -d, f64::INFINITY).unwrap();
            assert!(t2 > 1e-3 && n2.dot(-d) > 0.0);
        }
        // Misses.
        assert!(
            m.intersect(DVec3::new(5.0, 1.5, 0.0), DVec3::NEG_X, 1e9)
                .is_none()
        );
        assert!(
            m.intersect(DVec3::new(5.0, 0.0, 0.0), DVec3::X, 1e9)
                .is_none()
        );
        assert!(
            m.intersect(DVec3::new(5.0, 0.0, 0.0), DVec3::ZERO, 1e9)
                .is_none()
        );
    }

    #[test]
    fn no_leaks_from_inside_a_closed_cube() {
        // Rays from inside must always leave through some face, including
        // through the shared edges and corners (aimed at on purpose for half
        // of them) and along axis-parallel directions.
        let lo = DVec3::new(-1.3, -0.7, -2.1);
        let hi = DVec3::new(0.9, 1.7, 0.4);
        let m = Mesh::from_triangles(cube(lo, hi)).unwrap();
        // The cube's corners are f32-rounded.
        let (lo, hi) = m.bounds();
        let mut rng = Rng::new(7, 1);
        let corners: Vec<DVec3> = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        for k in 0..10_000 {
            let [a, b] = rng.next_2d();
            let c = rng.next_f64();
            let o = lo + (hi - lo) * DVec3::new(a, b, c);
            let d = match k % 4 {
                0 => random_dir(&mut rng),
                1 => {
                    // At a point on an edge.
                    let i = rng.next_below(8) as usize;
                    let axis = rng.next_below(3) as usize;
                    let mut p = corners[i];
                    p[axis] = lo[axis] + (hi[axis] - lo[axis]) * rng.next_f64();
                    (p - o).normalize()
                }
                2 => (corners[rng.next_below(8) as usize] - o).normalize(),
                _ => {
                    // At the diagonal of a face (shared by its two triangles).
                    let i = rng.next_below(8) as usize;
                    let j = i ^ [3, 5, 6][rng.next_below(3) as usize];
                    let s = rng.next_f64();
                    (corners[i] * (1.0 - s) + corners[j] * s - o).normalize()
                }
            };
            let hit = m.intersect(o, d, f64::INFINITY);
            assert!(hit.is_some(), "ray {k} from {o} along {d} leaked");
            let (t, n) = hit.unwrap();
            let p = o + d * t;
            assert!(p.cmpge(lo - 1e-9).all() && p.cmple(hi + 1e-9).all(), "{p}");
            assert!(n.dot(d) > 0.0, "inside rays meet outward normals");
        }
        for d in [
            DVec3::X,
            DVec3::NEG_X,
            DVec3::Y,
            DVec3::NEG_Y,
            DVec3::Z,
            DVec3::NEG_Z,
        ] {
            assert!(m.intersect(DVec3::ZERO, d, f64::INFINITY).is_some());
        }
    }

    /// A closed, subdivided octahedron pushed onto a sphere (and offset far
    /// from the origin): many shared edges and vertices in general position,
    /// spread over many BVH leaves.
    fn geodesic_sphere(centre: DVec3, r: f64, levels: usize) -> Vec<[DVec3; 3]> {
        let mut tris: Vec<[DVec3; 3]> = Vec::new();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let (a, b, c) = (DVec3::X * sx, DVec3::Y * sy, DVec3::Z * sz);
                    // Counterclockwise seen from outside.
                    tris.push(if sx * sy * sz > 0.0 {
                        [a, b, c]
                    } else {
                        [a, c, b]
                    });
                }
            }
        }
        for _ in 0..levels {
            let mut next = Vec::with_capacity(tris.len() * 4);
            for [a, b, c] in tris {
                let (ab, bc, ca) = (
                    ((a + b) * 0.5).normalize(),
                    ((b + c) * 0.5).normalize(),
                    ((c + a) * 0.5).normalize(),
                );
                next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
            tris = next;
        }
        tris.into_iter()
            .map(|t| t.map(|v| centre + v * r))
            .collect()
    }

    #[test]
    fn no_leaks_through_a_closed_sphere_far_from_the_origin() {
        let centre = DVec3::new(3.0e5, -4.7e6, -12.5);
        let tris = geodesic_sphere(centre, 2.5, 4);
        let m = Mesh::from_triangles(tris.clone()).unwrap();
        assert_eq!(m.triangle_count(), 8 * 256);
        let mut rng = Rng::new(9, 4);
        for k in 0..10_000 {
            let o =
                centre + (DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) - 0.5) * 2.0;
            // Aim at a vertex, an edge point or anywhere.
            let t = tris[rng.next_below(tris.len() as u64) as usize];
            let aim = match k % 3 {
                0 => t[rng.next_below(3) as usize],
                1 => t[0].lerp(t[1], rng.next_f64()),
                _ => o + random_dir(&mut rng),
            };
            let d = (aim - o).normalize();
            let (t, n) = m
                .intersect(o, d, f64::INFINITY)
                .unwrap_or_else(|| panic!("ray {k} from {o} along {d} leaked"));
            assert!(t > 0.0 && t < 6.0 && n.dot(d) > 0.0);
        }
    }

    #[test]
    fn bvh_matches_brute_force_on_a_triangle_soup() {
        let mut rng = Rng::new(11, 2);
        let mut soup = Vec::new();
        for _ in 0..3000 {
            let c = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 20.0
                - DVec3::splat(10.0);
            let s = 0.05 + 1.5 * rng.next_f64();
            soup.push([
                c + random_dir(&mut rng) * s,
                c + random_dir(&mut rng) * s,
                c + random_dir(&mut rng) * s,
            ]);
        }
        let m = Mesh::from_triangles(soup.clone()).unwrap();
        assert_eq!(m.triangle_count(), soup.len());
        let mut hits = 0;
        for k in 0..4000 {
            let o = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 30.0
                - DVec3::splat(15.0);
            let d = if k % 10 == 0 {
                DVec3::Y
            } else {
                random_dir(&mut rng)
            };
            let t_max = if k % 3 == 0 { 5.0 } else { f64::INFINITY };
            let want = brute(&soup, o, d, t_max);
            let got = m.intersect(o, d, t_max);
            assert_eq!(got.map(|g| g.0), want, "ray {k}");
            assert_eq!(m.any_hit(o, d, t_max), want.is_some());
            if let Some((t, n)) = got {
                hits += 1;
                // The normal is that of a triangle at that distance.
                let p = o + d * t;
                assert!(soup.iter().any(|tri| {
                    let tn = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
                    (tn - n).length() < 1e-12 && (p - tri[0]).dot(tn).abs() < 1e-9
                }));
            }
        }
        assert!(hits > 500, "{hits}");
    }

    #[test]
    fn rejects_bad_triangle_lists() {
        assert!(Mesh::from_triangles(Vec::new()).is_err());
        let p = DVec3::ONE;
        assert!(Mesh::from_triangles(vec![[p, p, DVec3::ZERO]]).is_err());
        assert!(Mesh::from_triangles(vec![[DVec3::ZERO, DVec3::X, DVec3::X * 2.0]]).is_err());
        let e = Mesh::from_triangles(vec![[
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(f64::NAN, 0.0, 0.0),
        ]]);
        assert!(e.unwrap_err().contains("non-finite"));
        // Degenerate ones are dropped, the rest kept.
        let m = Mesh::from_triangles(vec![[p, p, p], [DVec3::ZERO, DVec3::X, DVec3::Y]]).unwrap();
        assert_eq!(m.triangle_count(), 1);
        assert!((m.area() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn axis_change_and_placement() {
        assert_eq!(
            gltf_to_shoal(DVec3::new(1.0, 2.0, 3.0)),
            DVec3::new(1.0, -3.0, 2.0)
        );
        let v = DVec3::new(0.3, -1.7, 2.2);
        assert!((gltf_to_shoal_matrix().transform_point3(v) - gltf_to_shoal(v)).length() < 1e-15);
        assert!((gltf_to_shoal_matrix().determinant() - 1.0).abs() < 1e-15);
        let p = Placement {
            position: DVec3::new(10.0, 20.0, -1.0),
            scale: 2.0,
            rotate_z_deg: 90.0,
        };
        // Scale (2, 0, 0) → (4, 0, 0); turn 90° → (0, 4, 0); move.
        let q = p.matrix().transform_point3(DVec3::new(2.0, 0.0, 0.0));
        assert!((q - DVec3::new(10.0, 24.0, -1.0)).length() < 1e-12, "{q}");
    }

    fn load_bytes(glb: Vec<u8>, placement: &Placement) -> Result<Mesh, MeshError> {
        Mesh::load_with(Path::new("mem/x.glb"), placement, &move |p: &Path| {
            if p == Path::new("mem/x.glb") {
                Ok(glb.clone())
            } else {
                Err(format!("no file {}", p.display()))
            }
        })
    }

    #[test]
    fn loads_glb_with_node_hierarchy_axis_change_and_placement() {
        // A unit cube [0,1]³ (glTF coordinates) under a parent translated by
        // (1, 2, 3) and a child scaled by 2: world box [1,3]×[2,4]×[3,5].
        let mut b = GltfBuilder::new();
        let (p, i) = glb_writer::box_mesh([0.0; 3], [1.0; 3]);
        let mesh = b.mesh("cube", &p, Some(&i), glb_writer::TRIANGLES);
        let child = b.node(
            "child",
            Some(mesh),
            NodeTransform::Trs {
                translation: [0.0; 3],
                rotation: [0.0, 0.0, 0.0, 1.0],
                scale: [2.0; 3],
            },
            vec![],
        );
        let parent = b.node(
            "parent",
            None,
            NodeTransform::Matrix([
                1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 2.0, 3.0, 1.0,
            ]),
            vec![child],
        );
        b.root(parent);
        let m = load_bytes(b.to_glb(), &Placement::default()).unwrap();
        assert_eq!(m.triangle_count(), 12);
        // (x, y, z) → (x, −z, y).
        let (lo, hi) = m.bounds();
        assert!((lo - DVec3::new(1.0, -5.0, 2.0)).length() < 1e-12, "{lo}");
        assert!((hi - DVec3::new(3.0, -3.0, 4.0)).length() < 1e-12, "{hi}");
        // Normals stay outward after the axis change: from above, +z.
        let (t, n) = m
            .intersect(DVec3::new(2.0, -4.0, 10.0), DVec3::NEG_Z, f64::INFINITY)
            .unwrap();
        assert!((t - 6.0).abs() < 1e-12 && (n - DVec3::Z).length() < 1e-12);

        // Placement: scale 0.5, turn 90° about z, move by (100, 0, −1).
        let pl = Placement {
            position: DVec3::new(100.0, 0.0, -1.0),
            scale: 0.5,
            rotate_z_deg: 90.0,
        };
        let m = load_bytes(b.to_glb(), &pl).unwrap();
        let (lo, hi) = m.bounds();
        // Scaled: [0.5,1.5]×[−2.5,−1.5]×[1,2]; turned (x,y)→(−y,x):
        // x∈[1.5,2.5], y∈[0.5,1.5]; moved.
        assert!((lo - DVec3::new(101.5, 0.5, 0.0)).length() < 1e-12, "{lo}");
        assert!((hi - DVec3::new(102.5, 1.5, 1.0)).length() < 1e-12, "{hi}");
        assert!((m.area() - 6.0 * 4.0 * 0.25).abs() < 1e-12);
    }

    #[test]
    fn mirrored_nodes_keep_outward_normals_and_strips_fans_read() {
        let mut b = GltfBuilder::new();
        let (p, i) = glb_writer::box_mesh([0.0; 3], [1.0; 3]);
        let mesh = b.mesh("cube", &p, Some(&i), glb_writer::TRIANGLES);
        let n = b.node(
            "mirror",
            Some(mesh),
            NodeTransform::Trs {
                translation: [0.0; 3],
                rotation: [0.0, 0.0, 0.0, 1.0],
                scale: [-1.0, 1.0, 1.0],
            },
            vec![],
        );
        b.root(n);
        // A quad as a strip (non-indexed) and as a fan, far away.
        let quad = [
            [10.0, 0.0, 0.0],
            [11.0, 0.0, 0.0],
            [10.0, 1.0, 0.0],
            [11.0, 1.0, 0.0],
        ];
        let s = b.mesh("strip", &quad, None, glb_writer::TRIANGLE_STRIP);
        let fan = [
            [20.0, 0.0, 0.0],
            [21.0, 0.0, 0.0],
            [21.0, 1.0, 0.0],
            [20.0, 1.0, 0.0],
        ];
        let f = b.mesh("fan", &fan, Some(&[0, 1, 2, 3]), glb_writer::TRIANGLE_FAN);
        let pts = b.mesh("points", &quad, None, glb_writer::POINTS);
        for (name, m) in [("s", s), ("f", f), ("p", pts)] {
            let k = b.node(name, Some(m), NodeTransform::Identity, vec![]);
            b.root(k);
        }
        let m = load_bytes(b.to_glb(), &Placement::default()).unwrap();
        assert_eq!(m.triangle_count(), 12 + 2 + 2);
        let mut rng = Rng::new(3, 3);
        for _ in 0..200 {
            let o = DVec3::new(-0.5, -0.5, 0.5)
                + (DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) - 0.5) * 0.9;
            let d = random_dir(&mut rng);
            let (_, n) = m.intersect(o, d, f64::INFINITY).unwrap();
            assert!(
                n.dot(d) > 0.0,
                "outward normal from inside the mirrored cube"
            );
        }
        // Both quads face glTF +z, i.e. Shoal −y, and have area 1.
        for x in [10.5, 20.5] {
            let (t, n) = m
                .intersect(DVec3::new(x, -5.0, 0.5), DVec3::Y, 1e9)
                .unwrap();
            assert!((t - 5.0).abs() < 1e-12 && (n - DVec3::NEG_Y).length() < 1e-12);
        }
        assert!((m.area() - 6.0 - 2.0).abs() < 1e-12);
    }

    #[test]
    fn gltf_with_external_and_embedded_buffers() {
        let mut b = GltfBuilder::new();
        let (p, i) = glb_writer::box_mesh([0.0; 3], [2.0; 3]);
        let mesh = b.mesh("cube", &p, Some(&i), glb_writer::TRIANGLES);
        let n = b.node("n", Some(mesh), NodeTransform::Identity, vec![]);
        b.root(n);
        let dir = tempfile::tempdir().unwrap();
        let (json, bin) = b.to_gltf("cube%20data.bin");
        std::fs::write(dir.path().join("cube.gltf"), &json).unwrap();
        // Missing buffer: a clear error naming the resolved path.
        let e = Mesh::load(&dir.path().join("cube.gltf"), &Placement::default()).unwrap_err();
        match &e {
            MeshError::Buffer { uri, path, .. } => {
                assert_eq!(uri, "cube%20data.bin");
                assert_eq!(path, &dir.path().join("cube data.bin"));
            }
            other => panic!("{other:?}"),
        }
        std::fs::write(dir.path().join("cube data.bin"), &bin).unwrap();
        let m = Mesh::load(&dir.path().join("cube.gltf"), &Placement::default()).unwrap();
        assert!((m.area() - 24.0).abs() < 1e-12);
        // The same buffer as a base64 data URI.
        let (json, _) = b.to_gltf(&format!(
            "data:application/octet-stream;base64,{}",
            glb_writer::base64_encode(&bin)
        ));
        std::fs::write(dir.path().join("embedded.gltf"), &json).unwrap();
        let m = Mesh::load(&dir.path().join("embedded.gltf"), &Placement::default()).unwrap();
        assert!((m.area() - 24.0).abs() < 1e-12);
    }

    #[test]
    fn bad_files_are_errors_not_panics() {
        let pl = Placement::default();
        let e = Mesh::load(Path::new("/nonexistent/dir/x.glb"), &pl).unwrap_err();
        assert!(matches!(e, MeshError::Read { .. }), "{e:?}");
        for bytes in [
            b"".to_vec(),
            b"hello world".to_vec(),
            b"glTF".to_vec(),
            b"glTF\x02\0\0\0\x05\0\0\0".to_vec(),
            b"glTF\x02\0\0\0\xff\xff\xff\xff........".to_vec(),
            b"glTF\x01\0\0\0\x20\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0".to_vec(),
            b"{ not json".to_vec(),
            b"{}".to_vec(),
            br#"{"asset":{"version":"2.0"}}"#.to_vec(),
            br#"{"asset":{"version":"2.0"},"extensionsRequired":["KHR_draco_mesh_compression"]}"#
                .to_vec(),
            br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"children":[0]}]}"#
                .to_vec(),
        ] {
            let r = load_bytes(bytes.clone(), &pl);
            assert!(r.is_err(), "{:?}", String::from_utf8_lossy(&bytes));
        }
        // Truncations and byte flips of a valid GLB never panic.
        let mut b = GltfBuilder::new();
        let (p, i) = glb_writer::box_mesh([0.0; 3], [1.0; 3]);
        let mesh = b.mesh("cube", &p, Some(&i), glb_writer::TRIANGLES);
        let n = b.node("n", Some(mesh), NodeTransform::Identity, vec![]);
        b.root(n);
        let good = b.to_glb();
        assert!(load_bytes(good.clone(), &pl).is_ok());
        for cut in (0..good.len()).step_by(7) {
            let _ = load_bytes(good[..cut].to_vec(), &pl);
        }
        let mut rng = Rng::new(5, 5);
        for _ in 0..2000 {
            let mut g = good.clone();
            for _ in 0..1 + rng.next_below(4) {
                let k = rng.next_below(g.len() as u64) as usize;
                g[k] = rng.next_u64() as u8;
            }
            let _ = load_bytes(g, &pl);
        }
        // Non-finite vertices and bad placement.
        let mut b = GltfBuilder::new();
        let mesh = b.mesh(
            "nan",
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, f32::NAN, 0.0]],
            None,
            glb_writer::TRIANGLES,
        );
        let n = b.node("n", Some(mesh), NodeTransform::Identity, vec![]);
        b.root(n);
        assert!(matches!(
            load_bytes(b.to_glb(), &pl),
            Err(MeshError::NonFinite(_))
        ));
        let bad = Placement {
            scale: 0.0,
            ..Placement::default()
        };
        assert!(matches!(
            load_bytes(good, &bad),
            Err(MeshError::Placement(_))
        ));
    }

    #[test]
    fn base64_and_percent_decoding() {
        for s in [&b""[..], b"a", b"ab", b"abc", b"abcd", b"\x00\xff\x10hello"] {
            assert_eq!(base64_decode(&glb_writer::base64_encode(s)).unwrap(), s);
        }
        assert_eq!(base64_decode("aGk=").unwrap(), b"hi");
        assert!(base64_decode("a*b").is_none());
        assert_eq!(percent_decode("a%20b%2"), "a b%2");
        assert_eq!(percent_decode("%zz"), "%zz");
    }

    #[test]
    #[ignore = "timing, not a check: cargo test --release --lib bvh_timing -- --ignored --nocapture"]
    fn bvh_timing() {
        let tris = geodesic_sphere(DVec3::ZERO, 10.0, 7); // 131 072 triangles
        let t0 = std::time::Instant::now();
        let m = Mesh::from_triangles(tris).unwrap();
        let build = t0.elapsed().as_secs_f64();
        let mut rng = Rng::new(2, 2);
        let rays: Vec<(DVec3, DVec3)> = (0..1_000_000)
            .map(|_| (random_dir(&mut rng) * 30.0, random_dir(&mut rng)))
            .collect();
        let t0 = std::time::Instant::now();
        let hits = rays
            .iter()
            .filter(|(o, d)| m.intersect(*o, *d, f64::INFINITY).is_some())
            .count();
        let trace = t0.elapsed().as_secs_f64();
        println!(
            "{} triangles, {} nodes: build {build:.3} s; {:.2} M rays/s ({hits} hits)",
            m.triangle_count(),
            m.bvh.node_count(),
            rays.len() as f64 / trace / 1e6
        );
    }
}
