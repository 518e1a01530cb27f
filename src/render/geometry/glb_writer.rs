//! A minimal glTF 2.0 writer (GLB, or `.gltf` JSON + `.bin`), for tests and
//! for the example meshes shipped in `lang_examples/`.
//!
//! Why hand-written: the `gltf` crate only reads. This writes exactly what
//! [`super::mesh`] reads — float VEC3 positions, optional u16/u32 indices,
//! a node hierarchy with matrix or TRS transforms — per the glTF 2.0
//! specification §4.4 (GLB): a 12-byte header (`glTF`, version 2, total
//! length), a JSON chunk padded with spaces to 4 bytes, then a BIN chunk
//! padded with zeros. Output is deterministic (sorted JSON keys, shortest
//! float text), so committed files can be checked against regeneration.
//!
//! Coordinates here are glTF's (y up); see [`super::mesh`] for the mapping
//! to Shoal's z-up frame.

use serde_json::{Value, json};

/// Primitive mode `POINTS`.
pub const POINTS: u32 = 0;
/// Primitive mode `LINES`.
pub const LINES: u32 = 1;
/// Primitive mode `TRIANGLES`.
pub const TRIANGLES: u32 = 4;
/// Primitive mode `TRIANGLE_STRIP`.
pub const TRIANGLE_STRIP: u32 = 5;
/// Primitive mode `TRIANGLE_FAN`.
pub const TRIANGLE_FAN: u32 = 6;

/// A node's local transform.
#[derive(Clone, Debug)]
pub enum NodeTransform {
    Identity,
    /// Column-major 4×4 matrix.
    Matrix([f32; 16]),
    /// Translation, rotation quaternion `[x, y, z, w]`, scale.
    Trs {
        translation: [f32; 3],
        rotation: [f32; 4],
        scale: [f32; 3],
    },
}

/// Accumulates meshes and nodes, then writes GLB or glTF.
#[derive(Default)]
pub struct GltfBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    roots: Vec<usize>,
}

/// An f32 as the shortest decimal that reads back as the same f32 (so
/// `0.2f32` is written `0.2`, not `0.20000000298023224`).
fn num(x: f32) -> Value {
    if !x.is_finite() {
        // JSON has no NaN; only positions (in the binary chunk) may be
        // non-finite, and their min/max are then written as 0.
        return json!(0.0);
    }
    json!(x.to_string().parse::<f64>().unwrap_or(x as f64))
}

impl GltfBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `bytes` as a buffer view aligned to 4 bytes; its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": self.bin.len(),
            "byteLength": bytes.len(),
        }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// Adds a mesh of one primitive: `positions` (glTF coordinates, m),
    /// `indices` (written as u16 when they fit, else u32; `None` for a
    /// non-indexed primitive) and `mode` (e.g. [`TRIANGLES`]). Returns the
    /// mesh index.
    pub fn mesh(
        &mut self,
        name: &str,
        positions: &[[f32; 3]],
        indices: Option<&[u32]>,
        mode: u32,
    ) -> usize {
        let bytes: Vec<u8> = positions
            .iter()
            .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()))
            .collect();
        let pv = self.view(&bytes);
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        self.accessors.push(json!({
            "bufferView": pv,
            "componentType": 5126,
            "count": positions.len(),
            "type": "VEC3",
            "min": lo.map(num),
            "max": hi.map(num),
        }));
        let pa = self.accessors.len() - 1;
        let mut prim = json!({ "attributes": { "POSITION": pa }, "mode": mode });
        if let Some(idx) = indices {
            let small = idx.iter().all(|&i| i < u16::MAX as u32);
            let bytes: Vec<u8> = if small {
                idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()
            } else {
                idx.iter().flat_map(|&i| i.to_le_bytes()).collect()
            };
            let iv = self.view(&bytes);
            self.accessors.push(json!({
                "bufferView": iv,
                "componentType": if small { 5123 } else { 5125 },
                "count": idx.len(),
                "type": "SCALAR",
            }));
            prim["indices"] = json!(self.accessors.len() - 1);
        }
        self.meshes
            .push(json!({ "name": name, "primitives": [prim] }));
        self.meshes.len() - 1
    }

    /// Adds a node; returns its index. `children` are node indices.
    pub fn node(
        &mut self,
        name: &str,
        mesh: Option<usize>,
        transform: NodeTransform,
        children: Vec<usize>,
    ) -> usize {
        let mut n = json!({ "name": name });
        if let Some(m) = mesh {
            n["mesh"] = json!(m);
        }
        if !children.is_empty() {
            n["children"] = json!(children);
        }
        match transform {
            NodeTransform::Identity => {}
            NodeTransform::Matrix(m) => n["matrix"] = json!(m.map(num)),
            NodeTransform::Trs {
                translation,
                rotation,
                scale,
            } => {
                n["translation"] = json!(translation.map(num));
                n["rotation"] = json!(rotation.map(num));
                n["scale"] = json!(scale.map(num));
            }
        }
        self.nodes.push(n);
        self.nodes.len() - 1
    }

    /// Makes `node` a root of the (default) scene.
    pub fn root(&mut self, node: usize) {
        self.roots.push(node);
    }

    fn json(&self, uri: Option<&str>) -> Value {
        let mut buffer = json!({ "byteLength": self.bin.len() });
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        json!({
            "asset": { "version": "2.0", "generator": "shoal glb_writer" },
            "scene": 0,
            "scenes": [{ "nodes": self.roots }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [buffer],
        })
    }

    /// The binary glTF file.
    pub fn to_glb(&self) -> Vec<u8> {
        let mut js = serde_json::to_vec(&self.json(None)).unwrap_or_default();
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + js.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }

    /// A `.gltf` JSON text whose buffer is `bin_uri` (a relative file name
    /// or a `data:` URI), and the buffer's bytes.
    pub fn to_gltf(&self, bin_uri: &str) -> (String, Vec<u8>) {
        let text = serde_json::to_string_pretty(&self.json(Some(bin_uri))).unwrap_or_default();
        (text, self.bin.clone())
    }
}

/// Standard base64 with padding (for `data:` URIs in tests).
pub fn base64_encode(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The 8 corners and 12 triangles (counterclockwise seen from outside) of
/// the axis-aligned box `[lo, hi]`.
pub fn box_mesh(lo: [f32; 3], hi: [f32; 3]) -> (Vec<[f32; 3]>, Vec<u32>) {
    let corner = |i: u32| {
        [
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        ]
    };
    let pos: Vec<[f32; 3]> = (0..8).map(corner).collect();
    // Each face as a cycle of corners, then oriented outward.
    let faces: [([u32; 4], usize, f32); 6] = [
        ([0, 2, 6, 4], 0, -1.0),
        ([1, 3, 7, 5], 0, 1.0),
        ([0, 1, 5, 4], 1, -1.0),
        ([2, 3, 7, 6], 1, 1.0),
        ([0, 1, 3, 2], 2, -1.0),
        ([4, 5, 7, 6], 2, 1.0),
    ];
    let mut idx = Vec::with_capacity(36);
    for (mut q, axis, sign) in faces {
        let p = |i: u32| glam::Vec3::from_array(pos[i as usize]);
        let n = (p(q[1]) - p(q[0])).cross(p(q[2]) - p(q[0]));
        if n[axis] * sign < 0.0 {
            q.reverse();
        }
        idx.extend_from_slice(&[q[0], q[1], q[2], q[0], q[2], q[3]]);
    }
    (pos, idx)
}

/// The example harbour pier of `lang_examples/pier.glb`, in glTF
/// coordinates (y up; Shoal's (X, Y, Z) is glTF's (X, Z, −Y)):
///
/// - a deck 40.4 m long (glTF x, Shoal east–west), 4 m wide, 0.4 m thick,
///   its top 1.5 m above the water: y ∈ [1.1, 1.5];
/// - 18 square pilings 0.4 m wide, every 5 m (x = −20, −15, …, 20) along
///   both long edges (flush with them), from 7 m below the surface up to
///   the deck's underside — one mesh, instanced by 18 translated nodes;
/// - all under one root node `pier`, origin at the deck's centre at the
///   waterline, so `position =` in the scene puts the pier's centre there.
///
/// 19 closed boxes, 228 triangles.
pub fn harbour_pier() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let (p, i) = box_mesh([-20.2, 1.1, -2.0], [20.2, 1.5, 2.0]);
    let deck = b.mesh("deck", &p, Some(&i), TRIANGLES);
    let (p, i) = box_mesh([-0.2, -7.0, -0.2], [0.2, 1.1, 0.2]);
    let piling = b.mesh("piling", &p, Some(&i), TRIANGLES);
    let mut children = vec![b.node("deck", Some(deck), NodeTransform::Identity, vec![])];
    for side in [-1.8f32, 1.8] {
        for k in 0..9 {
            let x = -20.0 + 5.0 * k as f32;
            children.push(b.node(
                &format!("piling_{}_{k}", if side < 0.0 { "n" } else { "s" }),
                Some(piling),
                NodeTransform::Trs {
                    translation: [x, 0.0, side],
                    rotation: [0.0, 0.0, 0.0, 1.0],
                    scale: [1.0, 1.0, 1.0],
                },
                vec![],
            ));
        }
    }
    let root = b.node("pier", None, NodeTransform::Identity, children);
    b.root(root);
    b
}

/// The survey target of `lang_examples/target.glb` (diver_torch.shoal): a
/// panel 1 m square and 10 cm thick lying on its origin, glTF y up, so
/// `position =` in the scene puts its underside's centre there. One closed
/// box, 12 triangles.
pub fn survey_target() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let (p, i) = box_mesh([-0.5, 0.0, -0.5], [0.5, 0.1, 0.5]);
    let panel = b.mesh("panel", &p, Some(&i), TRIANGLES);
    let root = b.node("target", Some(panel), NodeTransform::Identity, vec![]);
    b.root(root);
    b
}

/// The broken meshes `tests/diagnostics/meshes/` holds for the golden
/// diagnostics: `(file name, bytes)`.
pub fn diagnostic_fixtures() -> Vec<(&'static str, Vec<u8>)> {
    let mut points = GltfBuilder::new();
    let m = points.mesh(
        "survey_points",
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        None,
        POINTS,
    );
    let n = points.node("points", Some(m), NodeTransform::Identity, vec![]);
    points.root(n);
    let mut nan = GltfBuilder::new();
    let m = nan.mesh(
        "broken",
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, f32::NAN, 0.0]],
        None,
        TRIANGLES,
    );
    let n = nan.node("broken", Some(m), NodeTransform::Identity, vec![]);
    nan.root(n);
    vec![
        ("points_only.glb", points.to_glb()),
        ("nan_vertex.glb", nan.to_glb()),
        // A text file with a .glb name.
        (
            "not_a_mesh.glb",
            b"solid cube\n  facet normal 0 0 1\nendsolid\n".to_vec(),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::super::mesh::{Mesh, Placement};
    use super::*;
    use glam::DVec3;
    use std::path::Path;

    fn repo(p: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
    }

    #[test]
    fn glb_layout_follows_the_spec() {
        let glb = harbour_pier().to_glb();
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(u32::from_le_bytes(glb[4..8].try_into().unwrap()), 2);
        assert_eq!(
            u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
            glb.len()
        );
        let jl = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        assert_eq!(&glb[16..20], b"JSON");
        assert_eq!(jl % 4, 0);
        let js: Value = serde_json::from_slice(&glb[20..20 + jl]).unwrap();
        assert_eq!(js["asset"]["version"], "2.0");
        let bl = u32::from_le_bytes(glb[20 + jl..24 + jl].try_into().unwrap()) as usize;
        assert_eq!(&glb[24 + jl..28 + jl], b"BIN\0");
        assert_eq!(bl % 4, 0);
        assert_eq!(28 + jl + bl, glb.len());
        assert!(js["buffers"][0]["byteLength"].as_u64().unwrap() as usize <= bl);
        // Deterministic.
        assert_eq!(glb, harbour_pier().to_glb());
    }

    #[test]
    fn committed_pier_loads_with_the_documented_shape() {
        let path = repo("lang_examples/pier.glb");
        let m = Mesh::load(&path, &Placement::default()).unwrap();
        assert_eq!(m.triangle_count(), 19 * 12);
        let (lo, hi) = m.bounds();
        // Shoal: x along the pier, y across, z up; deck top 1.5 m, pilings to −7 m.
        assert!((lo - DVec3::new(-20.2, -2.0, -7.0)).length() < 1e-6, "{lo}");
        assert!((hi - DVec3::new(20.2, 2.0, 1.5)).length() < 1e-6, "{hi}");
        // From above, the deck top at z = 1.5 facing up; from below between
        // the pilings, its underside at z = 1.1 facing down.
        let (t, n) = m
            .intersect(DVec3::new(2.5, 0.0, 10.0), DVec3::NEG_Z, 1e3)
            .unwrap();
        assert!((t - 8.5).abs() < 1e-6 && (n - DVec3::Z).length() < 1e-6);
        let (t, n) = m
            .intersect(DVec3::new(2.5, 0.0, -3.0), DVec3::Z, 1e3)
            .unwrap();
        assert!((t - 4.1).abs() < 1e-6 && (n - DVec3::NEG_Z).length() < 1e-6);
        // A horizontal ray 3 m down along the north edge meets the first
        // piling's west face at x = −20.2.
        let (t, n) = m
            .intersect(DVec3::new(-30.0, 1.8, -3.0), DVec3::X, 1e3)
            .unwrap();
        assert!((t - 9.8).abs() < 1e-6 && (n - DVec3::NEG_X).length() < 1e-6);
        // Between the two rows of pilings, nothing under the deck.
        assert!(
            m.intersect(DVec3::new(-30.0, 0.0, -3.0), DVec3::X, 1e3)
                .is_none()
        );
        let area =
            2.0 * (40.4 * 4.0 + 40.4 * 0.4 + 4.0 * 0.4) + 18.0 * (4.0 * 0.4 * 8.1 + 2.0 * 0.16);
        assert!((m.area() - area).abs() < 1e-3, "{}", m.area());
        let size = std::fs::metadata(&path).unwrap().len();
        assert!(size < 50_000, "{size} bytes");
    }

    #[test]
    fn committed_meshes_match_their_generator() {
        // Regenerate with: cargo test --release --lib write_example_meshes -- --ignored
        let pier = std::fs::read(repo("lang_examples/pier.glb")).unwrap();
        assert!(
            pier == harbour_pier().to_glb(),
            "lang_examples/pier.glb is stale"
        );
        let target = std::fs::read(repo("lang_examples/target.glb")).unwrap();
        assert!(
            target == survey_target().to_glb(),
            "lang_examples/target.glb is stale"
        );
        for (name, bytes) in diagnostic_fixtures() {
            let p = repo(&format!("tests/diagnostics/meshes/{name}"));
            assert!(
                std::fs::read(&p).unwrap() == bytes,
                "{} is stale",
                p.display()
            );
        }
    }

    #[test]
    #[ignore = "writes the committed example meshes"]
    fn write_example_meshes() {
        std::fs::write(repo("lang_examples/pier.glb"), harbour_pier().to_glb()).unwrap();
        std::fs::write(repo("lang_examples/target.glb"), survey_target().to_glb()).unwrap();
        let dir = repo("tests/diagnostics/meshes");
        std::fs::create_dir_all(&dir).unwrap();
        for (name, bytes) in diagnostic_fixtures() {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
    }
}
