//! The water column prepared for transport: homogeneous slabs with their
//! extinction, albedo and phase function per band, the bottom, the solids
//! (shaped floor and objects), the surface and the water's refractive index.
//! Every integrator (pass 1, the march, the reference tracer) reads the same
//! prepared column.

use crate::optics::phase::PhaseMixture;
use crate::scene::ir;

/// One homogeneous slab prepared for transport.
#[derive(Clone, Debug)]
pub struct Slab {
    /// Depth of the top, m.
    pub top: f64,
    /// Depth of the bottom, m (+inf for the last slab of an open column).
    pub bottom: f64,
    /// Extinction per band, 1/m.
    pub c: Vec<f64>,
    /// Single-scattering albedo per band.
    pub albedo: Vec<f64>,
    pub phase: PhaseMixture,
}

/// The water column prepared for transport.
pub struct Column {
    pub slabs: Vec<Slab>,
    /// Bottom depth (the deepest point) and Lambertian reflectance per band.
    pub bottom: Option<(f64, Vec<f64>)>,
    /// The shaped floor and the objects.
    pub solids: crate::render::geometry::Solids,
    /// Refractive index of the water per band.
    pub n: Vec<f64>,
    /// The air/water interface.
    pub surface: crate::render::surface::SurfaceModel,
    /// The expected-upwelling tables of the slabs' phase functions, built
    /// on first use and shared by every pass-1 run of the render.
    upwelling: std::sync::OnceLock<crate::render::upwelling::UpwellingTables>,
}

impl Column {
    /// Builds the column from the scene. Errors name the slab that is invalid.
    pub fn new(scene: &ir::Scene) -> Result<Column, String> {
        let nb = scene.bands.len();
        let mut slabs = Vec::new();
        for s in &scene.medium.slabs {
            let mix = PhaseMixture::from_scatterers(&s.scatterers)
                .map_err(|e| format!("slab at {} m: {e}", s.top_m))?;
            let c: Vec<f64> = (0..nb).map(|b| s.c(b)).collect();
            let w: Vec<f64> = (0..nb)
                .map(|b| if c[b] > 0.0 { s.b(b) / c[b] } else { 0.0 })
                .collect();
            slabs.push(Slab {
                top: s.top_m,
                bottom: s.bottom_m.unwrap_or(f64::INFINITY),
                c,
                albedo: w,
                phase: mix,
            });
        }
        let bottom = scene
            .bottom
            .as_ref()
            .map(|b| (b.depth_m, b.reflectance.clone()));
        let surface = crate::render::surface::SurfaceModel::new(&scene.surface)?;
        let solids = crate::render::geometry::Solids::new(scene)?;
        Ok(Column {
            slabs,
            bottom,
            solids,
            n: scene.surface.n_water.clone(),
            surface,
            upwelling: std::sync::OnceLock::new(),
        })
    }

    /// The tables of the expected upwelling crossings for this column
    /// (see `upwelling`), built once.
    pub fn upwelling_tables(&self) -> &crate::render::upwelling::UpwellingTables {
        self.upwelling
            .get_or_init(|| crate::render::upwelling::UpwellingTables::new(self))
    }

    /// The floor's depth at (x, y), m: the shaped floor's, or a flat
    /// bottom's; infinite without a bottom.
    pub fn floor_depth_at(&self, x: f64, y: f64) -> f64 {
        match (&self.solids.floor, &self.bottom) {
            (Some(f), _) => f.depth_at(x, y),
            (None, Some(b)) => b.0,
            _ => f64::INFINITY,
        }
    }

    /// The vertical component of the floor's upward normal at (x, y): 1 for
    /// a flat bottom (or none).
    pub fn floor_normal_z_at(&self, x: f64, y: f64) -> f64 {
        self.solids
            .floor
            .as_ref()
            .map_or(1.0, |f| f.normal_at(x, y).z)
    }

    /// The slab containing `depth`; at a boundary, the one a photon moving
    /// down (or up) enters.
    pub fn slab_index(&self, depth: f64, going_down: bool) -> usize {
        // The slab containing depth; at a boundary, the one the photon enters.
        let mut i = self
            .slabs
            .partition_point(|s| s.top <= depth)
            .saturating_sub(1);
        if !going_down && i > 0 && depth <= self.slabs[i].top {
            i -= 1;
        }
        i.min(self.slabs.len().saturating_sub(1))
    }
}

/// Optical depth from the surface down to `depth` in `band`.
pub fn optical_depth(col: &Column, depth: f64, band: usize) -> f64 {
    col.slabs
        .iter()
        .take_while(|s| s.top < depth)
        .map(|s| s.c[band] * (s.bottom.min(depth) - s.top))
        .sum()
}
