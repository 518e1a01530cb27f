//! `object NAME = mesh(..)`: a glTF mesh, its placement and material, checked as placed.

use super::*;

/// The range of a mesh's `scale`: micrometres to megametres per file unit.
/// Beyond it triangle areas overflow (1e300 made every face "degenerate").
pub const MESH_SCALE: (f64, f64) = (1e-6, 1e6);

impl Lower<'_, '_> {
    pub(super) fn object(&mut self, b: &Block, bands: &ir::Bands) -> Option<ir::Object> {
        let name = b.name.as_ref()?.name.clone();
        let (e, v) = self.block_value(b)?;
        let r = match &v {
            Value::Record(r) if r.kind_name() == "mesh" => r,
            _ => {
                self.err(Diagnostic::error(
                    "shoal::type::mismatch",
                    format!("an object is a `mesh(..)`, found {}", v.type_name()),
                    e.span,
                    "not a mesh",
                ));
                return None;
            }
        };
        let Some(Value::Text(path)) = r.fields.get("path").map(|f| f.value.clone()) else {
            return None;
        };
        let material = match r.fields.get("material") {
            Some(m) => match &m.value {
                Value::Record(mr) if mr.kind_name() == "lambertian" => {
                    let rf = mr.fields.get("reflectance")?;
                    let refl = self.spectrum_of(
                        &rf.value,
                        rf.value_span,
                        "reflectance",
                        Dim::NONE,
                        1.0,
                        bands,
                    )?;
                    if !self.in_unit_interval(&refl, bands, "reflectance", rf.value_span) {
                        return None;
                    }
                    ir::Material::Lambertian { reflectance: refl }
                }
                _ => {
                    self.type_err(m, "material", "a material such as `lambertian(0.2)`");
                    return None;
                }
            },
            None => ir::Material::Lambertian {
                reflectance: vec![0.2; bands.len()],
            },
        };
        let path_span = r.fields.get("path").map_or(e.span, |f| f.value_span);
        let placement = self.placement(r)?;
        let dir = self.ev.modules[0].dir.clone().unwrap_or_default();
        let full = dir.join(&path);
        let (mesh_sha256, bytes) = self.check_mesh(&path, &full, path_span, &placement)?;
        Some(ir::Object {
            name,
            mesh: full.to_string_lossy().into_owned(),
            mesh_sha256,
            bytes,
            placement,
            material,
            src: self.src(b.span),
        })
    }

    /// The optional `position`, `scale` and `rotate` of a `mesh(..)`.
    pub(super) fn placement(&mut self, r: &Record) -> Option<ir::Placement> {
        let mut f = Fields::new(r.clone(), "a mesh", &schema::MESH);
        f.get("path");
        f.get("material");
        let has = |n: &str| r.fields.contains_key(n);
        let position = if has("position") {
            self.vector(&mut f, "position", 3, Dim::LENGTH)
        } else {
            Some(vec![0.0; 3])
        };
        let scale = if has("scale") {
            self.field_quantity(&mut f, "scale")
                .map(|(v, s)| (v, Some(s)))
        } else {
            Some((1.0, None))
        };
        let rotate = if has("rotate") {
            self.field_quantity(&mut f, "rotate")
        } else {
            Some((0.0, r.span))
        };
        self.finish(f);
        let (position, (scale, scale_span), (rotate, rotate_span)) = (position?, scale?, rotate?);
        if !(MESH_SCALE.0..=MESH_SCALE.1).contains(&scale) {
            self.err(
                Diagnostic::error(
                    "shoal::range::value",
                    format!(
                        "a mesh's `scale` must lie in {:e} .. {:e}, found {scale}",
                        MESH_SCALE.0, MESH_SCALE.1
                    ),
                    scale_span.unwrap_or(r.span),
                    "out of range",
                )
                .with_help(
                    "`scale` is a dimensionless factor on the file's metres, e.g. `scale = 0.5`",
                ),
            );
            return None;
        }
        if !rotate.is_finite() || position.iter().any(|x| !x.is_finite()) {
            self.err(Diagnostic::error(
                "shoal::range::value",
                "a mesh's `position` and `rotate` must be finite",
                rotate_span,
                "not finite",
            ));
            return None;
        }
        Some(ir::Placement {
            position_m: [position[0], position[1], position[2]],
            scale,
            rotate_z_deg: rotate * DEG,
        })
    }

    /// Loads the mesh file once (no BVH) so that every mistake in it is a
    /// diagnostic on the path now rather than a failure at render time;
    /// returns the hash of the bytes read (the file and its buffers).
    pub(super) fn check_mesh(
        &mut self,
        path: &str,
        full: &std::path::Path,
        span: Span,
        placement: &ir::Placement,
    ) -> Option<(String, ir::MeshBytes)> {
        use crate::assets::gltf::{MeshError, recording, scan};
        let ev = &*self.ev;
        let (scanned, files) = recording(&|p| ev.read_bytes(p), |read| {
            scan(full, &placement.into(), read)
        });
        let err = match scanned {
            Ok(summary) => {
                // Vertices or a position far out (1e300 m) would reach the
                // renderer as infinities in the BVH: refused here, as a
                // sensor that far out is.
                let (lo, hi) = summary.bounds;
                let corners = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z];
                let what = format!("mesh `{path}` as placed");
                if summary.triangles > 0 && !self.in_world(&corners, span, &what) {
                    return None;
                }
                let bytes = ir::MeshBytes(std::sync::Arc::new(files));
                return Some((bytes.sha256(), bytes));
            }
            Err(e) => e,
        };
        let shown = full.display();
        let d = match err {
            MeshError::Read { error, .. } => {
                let mut d = Diagnostic::error(
                    "shoal::mesh::read",
                    format!("cannot read mesh `{path}`: {error}"),
                    span,
                    "this file",
                );
                let dir = full.parent().unwrap_or(std::path::Path::new(""));
                let name = full.file_name().map(|n| n.to_string_lossy().into_owned());
                let names: Vec<String> = self
                    .ev
                    .list_dir(dir)
                    .into_iter()
                    .filter(|n| {
                        let l = n.to_lowercase();
                        (l.ends_with(".glb") || l.ends_with(".gltf"))
                            // The file itself, there but refused (a link out
                            // of the allowed folders): no name to suggest.
                            && Some(n.as_str()) != name.as_deref()
                    })
                    .collect();
                let close = name
                    .as_deref()
                    .and_then(|n| suggest(n, names.iter().map(String::as_str)));
                d = match close {
                    Some(c) => {
                        let fixed = match path.rfind(['/', '\\']) {
                            Some(i) => format!("{}{c}", &path[..=i]),
                            None => c.to_string(),
                        };
                        d.with_help(format!("did you mean `{fixed}`? (looked for {shown})"))
                    }
                    None => d.with_help(format!(
                        "paths are relative to the scene file (looked for {shown})"
                    )),
                };
                d
            }
            MeshError::Buffer { uri, path: bp, error } => Diagnostic::error(
                "shoal::mesh::read",
                format!("mesh `{path}` needs the buffer `{uri}`, which cannot be read: {error}"),
                span,
                "this file",
            )
            .with_help(format!(
                "a .gltf's buffers are read from beside it (looked for {}); or export a single .glb",
                bp.display()
            )),
            MeshError::Format(m) => Diagnostic::error(
                "shoal::mesh::format",
                format!("`{path}` is not a readable glTF 2.0 file: {m}"),
                span,
                "not glTF",
            )
            .with_help("Shoal reads glTF 2.0: a .glb, or a .gltf with its .bin buffers (e.g. Blender's File › Export › glTF 2.0)"),
            MeshError::Unsupported(m) => Diagnostic::error(
                "shoal::mesh::unsupported",
                format!("`{path}`: {m}"),
                span,
                "not supported",
            ),
            MeshError::NoTriangles(m) => Diagnostic::error(
                "shoal::mesh::empty",
                format!("`{path}` has no triangles: {m}"),
                span,
                "no surface",
            )
            .with_help("an object needs faces (triangles); points and lines are skipped"),
            MeshError::NonFinite(m) => Diagnostic::error(
                "shoal::mesh::non_finite",
                format!("`{path}` has a vertex that is not a finite number: {m}"),
                span,
                "NaN or infinite vertex",
            )
            .with_help("re-export the model; check for NaN positions or a zero/huge node scale"),
            MeshError::Placement(m) => {
                Diagnostic::error("shoal::range::value", m, span, "bad placement")
            }
        };
        self.err(d);
        None
    }
}
