//! The scene graph: the plain-data intermediate representation between the
//! language front end and the renderer.
//!
//! Everything here is canonical and evaluated: every formula of the source has
//! already been sampled onto the scene's band grid (and, where it varies with
//! depth, onto a depth grid of homogeneous slabs), so the backend never parses
//! or interprets anything. Units are fixed and stated on each field: lengths in
//! metres, angles in degrees, wavelengths in nanometres, spectral irradiance in
//! W m⁻² nm⁻¹, spectral radiance in W m⁻² sr⁻¹ nm⁻¹.
//!
//! World frame: x east, y north, z up, z = 0 the mean water surface. Depth is
//! positive downward (`depth = -z`).
//!
//! All collections are `Vec` or `BTreeMap`, so serialising a scene is
//! deterministic: the same source always gives the same bytes.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A byte range in one source file, kept so later stages (plan, renderer) can
/// point diagnostics back at the text that caused them.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct SrcRef {
    /// Path (or module name, for the stdlib) of the file.
    pub file: String,
    /// Byte offset of the start.
    pub start: usize,
    /// Byte offset one past the end.
    pub end: usize,
}

/// A compiled scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Shoal version that produced this IR.
    pub version: String,
    pub bands: Bands,
    /// Everything that emits, in the order the source gives the kinds: the
    /// sun, the moon, the sky, then the lamps (at most one of each of the
    /// first three).
    pub lights: Vec<Light>,
    pub surface: Surface,
    pub medium: Medium,
    pub bottom: Option<Bottom>,
    pub objects: Vec<Object>,
    pub sensors: Vec<Sensor>,
    pub render: RenderSettings,
    /// Effective value of every `param`, printed back as Shoal text.
    pub params: BTreeMap<String, String>,
    /// Warnings the compiler raised (placeholders, sun below horizon, ...).
    pub warnings: Vec<String>,
    /// Axes of the scene's `sweep { … }` block (used by `shoal sweep`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sweep: Vec<SweepAxis>,
}

/// One light of a scene.
///
/// Why one list: a new kind of light is one variant here (and one file in
/// `render/lights/`), not a new field that every reader of the scene must
/// learn about.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Light {
    Sun(Sun),
    /// The moon (its irradiance measured or a labelled placeholder,
    /// [`Moon::placeholder`]).
    Moon(Moon),
    Sky(Sky),
    /// An artificial light: a torch, a floodlight, an ROV's lamp.
    Lamp(Lamp),
}

impl Light {
    /// The light's kind as the source writes its block.
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Sun(_) => "sun",
            Light::Moon(_) => "moon",
            Light::Sky(_) => "sky",
            Light::Lamp(_) => "lamp",
        }
    }
}

impl Scene {
    /// The sun, if the scene has one (above the horizon or not).
    pub fn sun(&self) -> Option<&Sun> {
        self.lights.iter().find_map(|l| match l {
            Light::Sun(s) => Some(s),
            _ => None,
        })
    }

    /// The moon, if the scene has one.
    pub fn moon(&self) -> Option<&Moon> {
        self.lights.iter().find_map(|l| match l {
            Light::Moon(m) => Some(m),
            _ => None,
        })
    }

    /// The sky, if the scene has one.
    pub fn sky(&self) -> Option<&Sky> {
        self.lights.iter().find_map(|l| match l {
            Light::Sky(s) => Some(s),
            _ => None,
        })
    }

    /// The lamps, in source order.
    pub fn lamps(&self) -> impl Iterator<Item = &Lamp> {
        self.lights.iter().filter_map(|l| match l {
            Light::Lamp(l) => Some(l),
            _ => None,
        })
    }

    /// Whether the scene has a lamp.
    pub fn has_lamps(&self) -> bool {
        self.lamps().next().is_some()
    }
}

/// One axis of a `sweep { param = [v1, v2, …] }` block: the param and the
/// source text of each value (compiled as an override, like `--set`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepAxis {
    pub param: String,
    pub values: Vec<String>,
}

/// The spectral grid. Bands are contiguous or not; each has a centre and a
/// width, and band-integrated quantities are value × width.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bands {
    /// Band centres in nm, strictly increasing.
    pub center_nm: Vec<f64>,
    /// Band widths in nm (the grid step; for a single band, 1 nm).
    pub width_nm: Vec<f64>,
    /// How spectra became one value per band.
    #[serde(default)]
    pub sampling: BandSampling,
    /// Per band, the mean extraterrestrial solar irradiance at 1 AU
    /// (Thuillier et al. 2003, `std.solar.extraterrestrial`), W m⁻² nm⁻¹,
    /// for nLw = Rrs·F0; None for a band outside the table's 300–1000 nm.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub solar_f0: Vec<Option<f64>>,
}

/// How a spectrum gives one value per band (docs/language.md, `bands`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BandSampling {
    /// The spectrum's mean over the band (band power = value × width).
    #[default]
    Mean,
    /// The spectrum's value at the band centre (monochromatic comparisons).
    Centre,
}

impl Bands {
    /// Number of bands.
    pub fn len(&self) -> usize {
        self.center_nm.len()
    }
    /// True when the grid has no band (never for a compiled scene).
    pub fn is_empty(&self) -> bool {
        self.center_nm.is_empty()
    }
}

/// The sun: a disk source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sun {
    /// Zenith angle of the disk centre, degrees (may exceed 90: below horizon).
    pub zenith_deg: f64,
    /// Azimuth of the sun, degrees clockwise from north (toward which the sun is seen).
    pub azimuth_deg: f64,
    /// Angular radius of the disk, degrees.
    pub half_angle_deg: f64,
    /// Spectral irradiance on a plane normal to the beam, W m⁻² nm⁻¹, per band.
    pub irradiance: Vec<f64>,
    /// Where the position came from, for the report.
    pub origin: String,
    pub src: SrcRef,
}

/// The moon: a disk source lit by the sun.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Moon {
    /// Zenith angle of the disk centre, degrees (may exceed 90: below horizon).
    pub zenith_deg: f64,
    /// Azimuth, degrees clockwise from north.
    pub azimuth_deg: f64,
    /// Angular radius of the disk, degrees.
    pub half_angle_deg: f64,
    /// Phase angle Sun–Moon–observer, degrees (0 full, 180 new).
    pub phase_angle_deg: f64,
    /// Spectral irradiance on a plane normal to the beam, W m⁻² nm⁻¹, per band.
    pub irradiance: Vec<f64>,
    /// True when `irradiance` is the placeholder reflection of the given
    /// sunlight (a Lambert sphere, `optics::moon`), not a measured lunar
    /// irradiance: results are then labelled as resting on a placeholder.
    pub placeholder: bool,
    /// Where the position came from, for the report.
    pub origin: String,
    pub src: SrcRef,
}

/// Angular distribution of sky radiance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SkyModel {
    /// L(θ) = L0.
    Uniform,
    /// L(θ) = L0 (1 + 2 cos θ) / 3: L0 is the zenith radiance; E = 7π L0 / 9.
    Cardioidal,
    /// CIE standard clear sky relative distribution, depending on the sun position.
    CieClear,
    /// A user table: radiance relative to L0 against zenith angle (degrees,
    /// increasing, covering 0..90°), azimuthally uniform, linear in angle.
    Tabulated {
        zenith_deg: Vec<f64>,
        relative: Vec<f64>,
    },
}

/// Sky dome: equal-solid-angle homogeneous quads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sky {
    pub model: SkyModel,
    /// Spectral radiance scale, W m⁻² sr⁻¹ nm⁻¹, per band (the model's L0).
    pub radiance: Vec<f64>,
    /// Number of zenith rings and azimuth sectors.
    pub quads: [u32; 2],
    pub src: SrcRef,
}

/// Wave height spectrum of a wind sea.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum WaveSpectrum {
    /// Fetch-limited JONSWAP (Hasselmann et al. 1973).
    Jonswap {
        wind_mps: f64,
        fetch_m: f64,
        gamma: f64,
    },
    /// Fully developed Pierson–Moskowitz.
    PiersonMoskowitz { wind_mps: f64 },
}

/// A resolved height field synthesised by FFT.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeightField {
    pub spectrum: WaveSpectrum,
    /// Wind direction, degrees clockwise from north (where the wind blows toward).
    pub wind_dir_deg: f64,
    /// Patch size in metres (x, y); the field tiles periodically.
    pub extent_m: [f64; 2],
    /// Grid resolution (x, y), powers of two not required.
    pub grid: [u32; 2],
    /// Seed of the random phases.
    pub seed: u64,
    /// Water depth for finite-depth dispersion, metres; None = deep water.
    pub depth_m: Option<f64>,
}

/// The air/water interface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    /// Refractive index of water relative to air, per band.
    pub n_water: Vec<f64>,
    /// Resolved waves, if any.
    pub heightfield: Option<HeightField>,
    /// Wind speed for the Cox–Munk sub-grid slope distribution, m/s; 0 = none
    /// (a flat facet). With a height field, the sub-grid part carries only the
    /// slope variance beyond the grid's resolution.
    pub subgrid_wind_mps: f64,
    pub src: SrcRef,
}

/// A phase function (normalised: ∫ β̃ dΩ = 1, units 1/sr).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Phase {
    Isotropic,
    /// Henyey–Greenstein with asymmetry g in (−1, 1).
    HenyeyGreenstein {
        g: f64,
    },
    /// alpha·HG(g1) + (1 − alpha)·HG(g2).
    TwoTermHg {
        alpha: f64,
        g1: f64,
        g2: f64,
    },
    /// Fournier–Forand, parameterised by its backscatter fraction bb/b.
    FournierForand {
        bb_ratio: f64,
    },
    /// Pure water: β̃ ∝ 1 + 0.835 cos²ψ.
    Water,
    /// Exact Rayleigh: 3/(16π)(1 + cos²ψ).
    Rayleigh,
    /// A tabulated function of scattering angle (renormalised by the renderer).
    Tabulated {
        name: String,
        angles_deg: Vec<f64>,
        values: Vec<f64>,
    },
}

/// One scatterer in a slab: its scattering coefficient and phase function.
/// The mixture's phase function is Σ (b_i / b) β̃_i per band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scatterer {
    pub name: String,
    pub phase: Phase,
    /// Scattering coefficient, 1/m, per band.
    pub b: Vec<f64>,
}

/// A homogeneous horizontal slab of water.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Slab {
    /// Depth of the top, m (≥ 0).
    pub top_m: f64,
    /// Depth of the bottom, m; None = unbounded.
    pub bottom_m: Option<f64>,
    /// Total absorption coefficient, 1/m, per band.
    pub a: Vec<f64>,
    /// Scatterers; total b is their sum.
    pub scatterers: Vec<Scatterer>,
}

impl Slab {
    /// Total scattering coefficient in one band.
    pub fn b(&self, band: usize) -> f64 {
        self.scatterers.iter().map(|s| s.b[band]).sum()
    }
    /// Beam attenuation c = a + b in one band.
    pub fn c(&self, band: usize) -> f64 {
        self.a[band] + self.b(band)
    }
}

/// The water column: slabs ordered from the surface down, contiguous.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Medium {
    pub name: String,
    pub slabs: Vec<Slab>,
    /// How a depth profile was cut into slabs (None when no property
    /// varies with z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<ProfileCut>,
    pub src: SrcRef,
}

/// How the compiler cut a depth profile into homogeneous slabs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProfileCut {
    /// Sub-slabs made from formulas of z.
    pub slabs: usize,
    /// The worst sub-slab's error bound, optical depths (see
    /// `lang::lower::PROFILE_TAU_ERROR`).
    pub tau_error: f64,
    /// Whether the cap on sub-slabs stopped the refinement somewhere (a
    /// `tau_error` above the bound without it: the thinnest sub-slab allowed
    /// did).
    pub capped: bool,
}

/// The sea floor: a Lambertian reflector, flat or shaped by a bathymetry grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bottom {
    /// The deepest point of the floor, m (the whole floor when flat): the
    /// water column ends here.
    pub depth_m: f64,
    /// Lambertian reflectance (albedo) per band, in [0, 1].
    pub reflectance: Vec<f64>,
    /// The floor's shape, when it is not flat.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bathymetry: Option<Bathymetry>,
    pub src: SrcRef,
}

impl Bottom {
    /// The shallowest point of the floor, m.
    pub fn shallowest_m(&self) -> f64 {
        self.bathymetry.as_ref().map_or(self.depth_m, |b| {
            b.depths_m.iter().cloned().fold(f64::INFINITY, f64::min)
        })
    }
}

/// A regular grid of sea-floor depths (positive down, m), sampled at cell
/// centres and interpolated bilinearly between them; beyond the grid the
/// edge values continue.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bathymetry {
    /// The file it came from (resolved path), for reports and watch.
    pub file: String,
    /// Scene (x, y) of the centre of cell (0, 0), m: the south-west corner cell.
    pub origin_m: [f64; 2],
    /// Cell size in x and y, m.
    pub cell_m: [f64; 2],
    /// Cells in x (columns) and y (rows).
    pub size: [usize; 2],
    /// Depths, m, row by row from the south (row 0 = smallest y).
    pub depths_m: Vec<f64>,
}

impl Bathymetry {
    /// The (x, y) extent covered by the cells: min and max corners, m.
    pub fn extent_m(&self) -> ([f64; 2], [f64; 2]) {
        let lo = [
            self.origin_m[0] - 0.5 * self.cell_m[0],
            self.origin_m[1] - 0.5 * self.cell_m[1],
        ];
        let hi = [
            lo[0] + self.size[0] as f64 * self.cell_m[0],
            lo[1] + self.size[1] as f64 * self.cell_m[1],
        ];
        (lo, hi)
    }

    /// Floor depth at scene (x, y), m (bilinear between cell centres).
    pub fn depth_at(&self, x: f64, y: f64) -> f64 {
        let [nx, ny] = self.size;
        let fx = ((x - self.origin_m[0]) / self.cell_m[0]).clamp(0.0, (nx - 1) as f64);
        let fy = ((y - self.origin_m[1]) / self.cell_m[1]).clamp(0.0, (ny - 1) as f64);
        let (i, j) = (
            (fx as usize).min(nx.saturating_sub(2)),
            (fy as usize).min(ny.saturating_sub(2)),
        );
        let (u, v) = (fx - i as f64, fy - j as f64);
        let at = |i: usize, j: usize| self.depths_m[j.min(ny - 1) * nx + i.min(nx - 1)];
        (1.0 - v) * ((1.0 - u) * at(i, j) + u * at(i + 1, j))
            + v * ((1.0 - u) * at(i, j + 1) + u * at(i + 1, j + 1))
    }
}

/// Surface material of an object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Material {
    Lambertian { reflectance: Vec<f64> },
}

/// A mesh object.
///
/// The IR names the file and carries the bytes the compiler read for it
/// (through the host's resolver, once), not its triangles: the renderer
/// builds the mesh from those bytes, so it renders exactly what was checked
/// and hashed, and reads nothing the host did not allow. A scene rebuilt
/// from JSON has no bytes; the renderer then reads the file and refuses it
/// unless its hash is still `mesh_sha256`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub name: String,
    /// Resolved path of the glTF/GLB file.
    pub mesh: String,
    /// SHA-256 (hex) of the glTF/GLB file's bytes followed by those of each
    /// external buffer it reads, in order: the scene hash (and with it sweep
    /// resume and provenance) changes when the mesh file does.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub mesh_sha256: String,
    /// What the compiler read: not serialised (the hash stands for it).
    #[serde(skip)]
    pub bytes: MeshBytes,
    /// Where the mesh goes, after the glTF (y-up) → Shoal (z-up) axis change.
    #[serde(default)]
    pub placement: Placement,
    pub material: Material,
    pub src: SrcRef,
}

/// The files a mesh was read from, in the order read: the glTF/GLB file,
/// then each external buffer, by resolved path. Shared, so cloning a scene
/// (a sweep compiles many) copies no bytes.
#[derive(Clone, Default, PartialEq)]
pub struct MeshBytes(pub std::sync::Arc<Vec<(std::path::PathBuf, Vec<u8>)>>);

impl MeshBytes {
    /// The bytes read for `path`, if the compiler read it.
    pub fn get(&self, path: &std::path::Path) -> Option<&[u8]> {
        self.0
            .iter()
            .find(|(p, _)| p == path)
            .map(|(_, b)| b.as_slice())
    }

    /// The hash recorded as [`Object::mesh_sha256`]: the SHA-256 of the one
    /// file, or of the files' hashes joined by newlines.
    pub fn sha256(&self) -> String {
        use crate::hash::sha256_hex;
        match self.0.as_slice() {
            [(_, b)] => sha256_hex(b),
            files => {
                let h: Vec<String> = files.iter().map(|(_, b)| sha256_hex(b)).collect();
                sha256_hex(h.join("\n").as_bytes())
            }
        }
    }

    /// Whether the compiler read nothing (a scene rebuilt from JSON).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The paths read, in order (watch mode watches them all).
    pub fn paths(&self) -> impl Iterator<Item = &std::path::Path> {
        self.0.iter().map(|(p, _)| p.as_path())
    }
}

impl std::fmt::Debug for MeshBytes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.0.iter().map(|(p, b)| (p, b.len())))
            .finish()
    }
}

/// An artificial light: a small glowing sphere (a diver's torch, a
/// floodlight, an ROV's lamp) whose intensity varies with the angle from
/// its aim.
///
/// Why a sphere and not a point: a camera can see it, and next-event
/// estimation of its light at a point closer than the radius (inside the
/// lamp, where there is no water) adds nothing, which bounds the
/// estimate's variance. Beyond the radius a Lambertian sphere's
/// irradiance is exactly that of a point at its centre.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lamp {
    pub name: String,
    /// Centre, world frame, m (z < 0 under water).
    pub position_m: [f64; 3],
    /// Unit vector along the beam's axis.
    pub aim: [f64; 3],
    /// Radius of the glowing sphere, m.
    pub radius_m: f64,
    pub beam: Beam,
    /// Spectral intensity along the axis, W sr⁻¹ nm⁻¹, per band.
    pub intensity: Vec<f64>,
    /// The camera it rides on (`on = "diver"`), for the report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on: Option<String>,
    pub src: SrcRef,
}

/// A lamp's intensity relative to its axis, against the angle θ from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Beam {
    /// The same in every direction.
    Isotropic,
    /// Full out to `cone_deg`, then falling smoothly (smoothstep in θ) to
    /// zero at `cone_deg + falloff_deg`.
    Spot { cone_deg: f64, falloff_deg: f64 },
    /// Measured: linear between the points, zero beyond the last angle.
    Tabulated {
        angle_deg: Vec<f64>,
        relative: Vec<f64>,
    },
}

impl Beam {
    /// Intensity relative to the axis at angle `theta_deg` from it.
    pub fn relative(&self, theta_deg: f64) -> f64 {
        match self {
            Beam::Isotropic => 1.0,
            Beam::Spot {
                cone_deg,
                falloff_deg,
            } => {
                if theta_deg <= *cone_deg {
                    1.0
                } else if theta_deg >= cone_deg + falloff_deg || *falloff_deg <= 0.0 {
                    0.0
                } else {
                    let x = 1.0 - (theta_deg - cone_deg) / falloff_deg;
                    x * x * (3.0 - 2.0 * x)
                }
            }
            Beam::Tabulated {
                angle_deg,
                relative,
            } => {
                let n = angle_deg.len();
                if n == 0 || theta_deg > angle_deg[n - 1] {
                    return 0.0;
                }
                let k = angle_deg.partition_point(|a| *a < theta_deg);
                if k == 0 {
                    return relative[0];
                }
                let (a0, a1) = (angle_deg[k - 1], angle_deg[k]);
                let t = if a1 > a0 {
                    (theta_deg - a0) / (a1 - a0)
                } else {
                    1.0
                };
                relative[k - 1] + t * (relative[k] - relative[k - 1])
            }
        }
    }

    /// The widest angle with light, degrees.
    pub fn extent_deg(&self) -> f64 {
        match self {
            Beam::Isotropic => 180.0,
            Beam::Spot {
                cone_deg,
                falloff_deg,
            } => (cone_deg + falloff_deg).min(180.0),
            Beam::Tabulated { angle_deg, .. } => angle_deg.last().copied().unwrap_or(0.0),
        }
    }

    /// ∫ relative(θ) dΩ over the sphere, sr: the lamp's power over its
    /// axial intensity (4π for an isotropic lamp), by Simpson's rule on
    /// 4096 intervals: within ~1e-6 of the integral even where a table's
    /// kinks fall between nodes, far below any Monte Carlo error.
    pub fn solid_angle(&self) -> f64 {
        if let Beam::Isotropic = self {
            return 4.0 * std::f64::consts::PI;
        }
        let top = self.extent_deg().to_radians();
        let n = 4096;
        let h = top / n as f64;
        let f = |t: f64| self.relative(t.to_degrees()) * t.sin();
        let mut s = f(0.0) + f(top);
        for i in 1..n {
            s += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        std::f64::consts::TAU * s * h / 3.0
    }
}

/// Placement of a mesh object: scale about the model origin, then turn about
/// the vertical, then move the origin to `position_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Where the model origin goes, m (x east, y north, z up).
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Uniform scale factor (> 0).
    #[serde(default = "one")]
    pub scale: f64,
    /// Turn about the vertical, degrees, counterclockwise seen from above.
    #[serde(default)]
    pub rotate_z_deg: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            position_m: [0.0; 3],
            scale: 1.0,
            rotate_z_deg: 0.0,
        }
    }
}

/// A radiometric quantity a radiometer can report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Quantity {
    /// Downwelling plane irradiance.
    Ed,
    /// Upwelling plane irradiance.
    Eu,
    /// Downwelling scalar irradiance.
    Eod,
    /// Upwelling scalar irradiance.
    Eou,
    /// Upwelling (nadir-viewing) radiance.
    Lu,
}

impl Quantity {
    /// All quantities, in report order.
    pub const ALL: [Quantity; 5] = [
        Quantity::Ed,
        Quantity::Eu,
        Quantity::Eod,
        Quantity::Eou,
        Quantity::Lu,
    ];
    /// The name used in the language and the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Ed => "Ed",
            Quantity::Eu => "Eu",
            Quantity::Eod => "Eod",
            Quantity::Eou => "Eou",
            Quantity::Lu => "Lu",
        }
    }
}

/// The products a radiometer reports (render::sensors::products), each with
/// the quantities it is computed from: `measure` may name a product, and
/// then measures those. The one list for the language and the renderer.
pub const PRODUCTS: &[(&str, &[Quantity])] = &[
    ("Rrs", &[]),
    ("nLw", &[]),
    ("R", &[Quantity::Ed, Quantity::Eu]),
    ("rrs", &[Quantity::Ed, Quantity::Lu]),
    ("mu_d", &[Quantity::Ed, Quantity::Eod]),
    ("mu_u", &[Quantity::Eu, Quantity::Eou]),
    ("Kd", &[Quantity::Ed]),
    ("Kd_layer", &[Quantity::Ed]),
    ("Ku", &[Quantity::Eu]),
    ("Ku_layer", &[Quantity::Eu]),
    ("KLu", &[Quantity::Lu]),
    ("KLu_layer", &[Quantity::Lu]),
];

/// A camera's detector, for its noise (output::noise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detector {
    /// Entrance pupil diameter, m.
    pub aperture_m: f64,
    /// Exposure (integration) time, s.
    pub exposure_s: f64,
    /// Quantum efficiency per band, in [0, 1].
    pub qe: Vec<f64>,
    /// Read noise, electrons rms.
    pub read_noise_e: f64,
}

/// A sensor's spectral response: its own bands, each a normalised weighting
/// of the simulation bands (weights sum to 1, so a flat spectrum reads its
/// flat value in every sensor band).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// How the curves were given (`gaussian` or `curves`), for the report.
    pub source: String,
    pub bands: Vec<SensorBand>,
}

/// One band of a sensor's response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorBand {
    pub name: String,
    /// Response-weighted mean wavelength over the simulation bands, nm.
    pub center_nm: f64,
    /// The width given (FWHM of a Gaussian), or a curve's equivalent width
    /// ∫R dλ / max R, nm.
    pub width_nm: f64,
    /// Per simulation band, ∫ R dλ over the band / ∫ R dλ over all bands.
    pub weights: Vec<f64>,
}

impl Response {
    /// `values` (one per simulation band) as one value per sensor band.
    pub fn apply(&self, values: &[f64]) -> Vec<f64> {
        self.bands
            .iter()
            .map(|s| s.weights.iter().zip(values).map(|(w, v)| w * v).sum())
            .collect()
    }

    /// Standard errors of [`Response::apply`]: the bands' errors are
    /// independent (each photon carries one band), so they add in quadrature.
    pub fn apply_stderr(&self, errors: &[f64]) -> Vec<f64> {
        self.bands
            .iter()
            .map(|s| {
                s.weights
                    .iter()
                    .zip(errors)
                    .map(|(w, e)| (w * e).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect()
    }
}

/// A sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sensor {
    /// A pinhole camera.
    Camera {
        name: String,
        position_m: [f64; 3],
        look_at_m: [f64; 3],
        up: [f64; 3],
        /// Horizontal field of view, degrees.
        fov_deg: f64,
        /// Width, height in pixels.
        resolution: [u32; 2],
        /// Images per sensor band as well (`NAME.response.*`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        response: Option<Response>,
        /// Photoelectrons and SNR per pixel and band (`NAME.snr.*`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        detector: Option<Detector>,
        src: SrcRef,
    },
    /// A profiling radiometer at a horizontal position.
    Radiometer {
        name: String,
        at_m: [f64; 2],
        /// Depths, m, positive downward, increasing.
        depths_m: Vec<f64>,
        measure: Vec<Quantity>,
        /// Side of the square it averages over, m, in scenes that are not
        /// horizontally homogeneous (None: the plan's default).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        footprint_m: Option<f64>,
        /// Where the above-surface radiance (Lw, Lsr, Lt) is viewed from:
        /// (zenith, azimuth) in degrees of the direction from the water to
        /// the sensor, azimuth clockwise from north; None = the nadir view.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        view_deg: Option<[f64; 2]>,
        /// Every quantity per sensor band as well (`sensor_bands` in the JSON).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        response: Option<Response>,
        src: SrcRef,
    },
}

impl Sensor {
    /// The sensor's spectral response, if it has one.
    pub fn response(&self) -> Option<&Response> {
        match self {
            Sensor::Camera { response, .. } | Sensor::Radiometer { response, .. } => {
                response.as_ref()
            }
        }
    }
}

impl Sensor {
    /// The sensor's name.
    pub fn name(&self) -> &str {
        match self {
            Sensor::Camera { name, .. } | Sensor::Radiometer { name, .. } => name,
        }
    }

    /// A camera's eye and its unit right, up and forward vectors (None for
    /// a radiometer): forward toward `look_at`, right = forward × up, up
    /// made square to both. The one frame the renderer's rays, the plan's
    /// footprint and a lamp riding on the camera share.
    pub fn camera_axes(&self) -> Option<[glam::DVec3; 4]> {
        let Sensor::Camera {
            position_m,
            look_at_m,
            up,
            ..
        } = self
        else {
            return None;
        };
        let eye = glam::DVec3::from_array(*position_m);
        let fwd = (glam::DVec3::from_array(*look_at_m) - eye).normalize_or_zero();
        let right = fwd.cross(glam::DVec3::from_array(*up)).normalize_or_zero();
        Some([eye, right, right.cross(fwd), fwd])
    }
}

/// Preset trading time for error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quality {
    Draft,
    Standard,
    Final,
}

/// Which pass-2 integrator renders sensors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Photon map + ray march (the method of Goodenough et al.).
    PhotonMap,
    /// Brute-force Monte Carlo reference.
    Path,
}

/// Render settings from the `render` block (the CLI may override them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    /// Photons to shoot; None = from the quality preset.
    pub photons: Option<u64>,
    pub quality: Quality,
    pub seed: u64,
    pub integrator: Integrator,
    /// What the propagation area of a scene that varies across the water
    /// covers (see `scene::plan`).
    #[serde(default, skip_serializing_if = "AreaCover::is_scene_extent")]
    pub area: AreaCover,
    /// The cameras' forward-peak cone, degrees (`render { camera_truncation
    /// = 60 deg }`): the peak inside it is followed by deflection (see
    /// render::integrators::peak::Peak); None = the default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_truncation_deg: Option<f64>,
}

/// What the propagation area of a scene that varies across the water (a
/// bathymetry grid, objects) covers: `render { area = … }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaCover {
    /// The scene's own extent: the grid, 30 m around each object and the
    /// radiometers' footprints. Cameras never change it (an edit of a
    /// camera reuses the light); beyond it a camera sees the area's light
    /// field repeated (a compiler warning says where).
    #[default]
    SceneExtent,
    /// Also every camera's view of the water (up to 5 km): exact where the
    /// cameras look, at the cost of spreading the photons wider.
    CameraViews,
}

impl AreaCover {
    /// Whether this is the default (kept out of the serialised scene, so
    /// the scene hash of a scene that does not name it is unchanged).
    pub fn is_scene_extent(&self) -> bool {
        *self == AreaCover::SceneExtent
    }
}
