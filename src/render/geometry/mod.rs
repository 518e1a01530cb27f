//! Solid geometry the light meets besides the air/water surface: the sea
//! floor (flat or a bathymetry height field) and mesh objects.
//!
//! Everything here answers one question for pass 1, pass 2 and the
//! reference tracer alike: where does a ray first hit something solid, and
//! which way does that surface face? Coordinates are the scene's: x east,
//! y north, z up, z = 0 the mean water surface.

pub mod bathymetry;
pub mod bvh;
pub mod glb_writer;
pub mod mesh;

pub use mesh::{Mesh, MeshError, Placement};

use glam::DVec3;

/// Which solid a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolidId {
    /// The sea floor.
    Bottom,
    /// Object `k` in the scene's object list.
    Object(u32),
}

/// The first intersection of a ray with a solid.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray direction, m.
    pub t: f64,
    /// Unit geometric normal, turned to face the side the ray came from.
    pub normal: DVec3,
    /// What was hit.
    pub solid: SolidId,
}

/// Turns `n` to face against `dir` (the side a ray along `dir` arrives from).
pub fn facing(n: DVec3, dir: DVec3) -> DVec3 {
    if n.dot(dir) > 0.0 { -n } else { n }
}

/// A scene object ready for intersection: its mesh and Lambertian
/// reflectance per band.
pub struct SolidObject {
    pub name: String,
    pub mesh: Mesh,
    pub reflectance: Vec<f64>,
}

/// Everything solid in the scene: the shaped floor (a flat one is the
/// column's last slab boundary and is handled there) and the objects.
#[derive(Default)]
pub struct Solids {
    pub floor: Option<bathymetry::Floor>,
    pub objects: Vec<SolidObject>,
    /// Highest point of any object, m (−∞ without objects): rays from the
    /// sky need testing only below it.
    pub top_z: f64,
}

/// Builds an object's mesh from the bytes the compiler read for it. A
/// scene without them (rebuilt from JSON) reads the files itself and
/// refuses them when they changed since the scene was compiled.
fn load_object(o: &crate::scene::ir::Object) -> Result<Mesh, String> {
    use std::path::Path;
    let path = Path::new(&o.mesh);
    let placement = Placement::from(&o.placement);
    if !o.bytes.is_empty() {
        let read = |p: &Path| {
            o.bytes
                .get(p)
                .map(<[u8]>::to_vec)
                .ok_or_else(|| format!("{} was not read when the scene was compiled", p.display()))
        };
        return Mesh::load_with(path, &placement, &read).map_err(|e| e.to_string());
    }
    let (mesh, files) = mesh::recording(
        &|p| crate::files::read_bytes(p, crate::files::MAX_INPUT_BYTES),
        |read| Mesh::load_with(path, &placement, read),
    );
    let mesh = mesh.map_err(|e| e.to_string())?;
    let now = crate::scene::ir::MeshBytes(std::sync::Arc::new(files)).sha256();
    if !o.mesh_sha256.is_empty() && now != o.mesh_sha256 {
        return Err(format!(
            "{} changed since the scene was compiled (SHA-256 {} then, {now} now): compile the scene again",
            path.display(),
            o.mesh_sha256
        ));
    }
    Ok(mesh)
}

impl Solids {
    /// Loads the scene's floor grid and meshes (the compiler has checked
    /// the files; an error here means one changed or vanished since).
    pub fn new(scene: &crate::scene::ir::Scene) -> Result<Solids, String> {
        let floor = scene
            .bottom
            .as_ref()
            .and_then(|b| b.bathymetry.as_ref())
            .map(bathymetry::Floor::new);
        let mut objects = Vec::new();
        let mut top_z = f64::NEG_INFINITY;
        for o in &scene.objects {
            let mesh = load_object(o).map_err(|e| format!("object `{}`: {e}", o.name))?;
            top_z = top_z.max(mesh.bounds().1.z);
            let crate::scene::ir::Material::Lambertian { reflectance } = &o.material;
            objects.push(SolidObject {
                name: o.name.clone(),
                mesh,
                reflectance: reflectance.clone(),
            });
        }
        Ok(Solids {
            floor,
            objects,
            top_z,
        })
    }

    /// Whether there is anything to hit.
    pub fn is_empty(&self) -> bool {
        self.floor.is_none() && self.objects.is_empty()
    }

    /// The nearest hit on an object within `t_max` (normal faced to the ray).
    pub fn object_hit(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (k, o) in self.objects.iter().enumerate() {
            let lim = best.map_or(t_max, |b| b.t);
            if let Some((t, n)) = o.mesh.intersect(origin, dir, lim) {
                best = Some(Hit {
                    t,
                    normal: facing(n, dir),
                    solid: SolidId::Object(k as u32),
                });
            }
        }
        best
    }

    /// The nearest hit on the floor or an object within `t_max`.
    pub fn hit(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<Hit> {
        let obj = self.object_hit(origin, dir, t_max);
        let lim = obj.map_or(t_max, |h| h.t);
        let floor = self.floor.as_ref().and_then(|f| {
            f.intersect(origin, dir, lim).map(|(t, n)| Hit {
                t,
                normal: n,
                solid: SolidId::Bottom,
            })
        });
        floor.or(obj)
    }

    /// Reflectance of what was hit in `band` (`bottom` for the floor).
    pub fn reflectance(&self, id: SolidId, bottom: &[f64], band: usize) -> f64 {
        match id {
            SolidId::Bottom => bottom.get(band).copied().unwrap_or(0.0),
            SolidId::Object(k) => self
                .objects
                .get(k as usize)
                .and_then(|o| o.reflectance.get(band).copied())
                .unwrap_or(0.0),
        }
    }
}
