//! Pinhole cameras above or under water.
//!
//! Above water a ray sees the sky (and the sun's disk) or meets the mean
//! surface: the Fresnel-reflected sky and sun glint, plus the water-leaving
//! radiance of the refracted ray (n² law). Under water a ray is marched
//! through the column; where it reaches the surface from below it sees the
//! sky through Snell's window and, beyond the critical angle, the water
//! itself by total internal reflection. Pixels are independent, with
//! per-pixel random streams, so images do not depend on thread count.

use crate::render::control::Control;
use crate::render::integrators::march::InWaterRadiance;
use crate::render::lights::Lights;
use crate::render::lights::lamp::Lamp;
use crate::render::rng::Rng;
use crate::scene::ir;
use glam::DVec3;
use rayon::prelude::*;

/// A rendered camera image: `data[(y * width + x) * bands + b]`, W m⁻² sr⁻¹ nm⁻¹.
pub struct CameraImage {
    pub width: usize,
    pub height: usize,
    pub bands: usize,
    pub data: Vec<f64>,
}

/// Renders one camera (None for a sensor that is not a camera).
pub fn render_camera(
    sensor: &ir::Sensor,
    marcher: &dyn InWaterRadiance,
    lights: &Lights,
    seed: u64,
    samples: u32,
) -> Option<CameraImage> {
    render_camera_tile(
        sensor,
        marcher,
        lights,
        seed,
        samples,
        None,
        Control::default(),
    )
}

/// [`render_camera`], checking `ctl`'s stop flag before every row and
/// pixel (once it is set the remaining pixels are left black and the caller
/// must discard the image) and counting rows done to its progress sink.
/// Without cancellation the image is bit-identical to [`render_camera`]'s.
pub fn render_camera_cancellable(
    sensor: &ir::Sensor,
    marcher: &dyn InWaterRadiance,
    lights: &Lights,
    seed: u64,
    samples: u32,
    ctl: Control,
) -> Option<CameraImage> {
    render_camera_tile(sensor, marcher, lights, seed, samples, None, ctl)
}

/// How many rows [`render_camera_tile`] renders for `sensor` (0 for a
/// radiometer): its progress total.
pub fn rows_to_render(sensor: &ir::Sensor, tile: Option<(usize, usize)>) -> u64 {
    match sensor {
        ir::Sensor::Camera { resolution, .. } => {
            let (y0, y1) = rows_of(resolution[1] as usize, tile);
            (y1 - y0) as u64
        }
        ir::Sensor::Radiometer { .. } => 0,
    }
}

/// Rows `[y0, y1)` of tile `k` of `n` of an image `height` rows high:
/// contiguous bands of rows, the first `height % n` one row taller.
pub fn tile_rows(height: usize, k: usize, n: usize) -> (usize, usize) {
    let n = n.max(1);
    let (q, r) = (height / n, height % n);
    let y0 = k * q + k.min(r);
    let y1 = y0 + q + usize::from(k < r);
    (y0.min(height), y1.min(height))
}

/// The rows `[y0, y1)` rendered of an image `height` rows high: all of
/// them, or tile `(k, n)`'s.
fn rows_of(height: usize, tile: Option<(usize, usize)>) -> (usize, usize) {
    tile.map_or((0, height), |(k, n)| tile_rows(height, k, n))
}

/// Renders one camera, or only the rows of tile `(k, n)` (see [`tile_rows`]):
/// then the image holds just those rows. Every pixel draws from its own
/// random stream keyed by its index in the full image, so stitched tiles are
/// bit-identical to the whole image. `ctl` as in [`render_camera_cancellable`].
pub fn render_camera_tile(
    sensor: &ir::Sensor,
    marcher: &dyn InWaterRadiance,
    lights: &Lights,
    seed: u64,
    samples: u32,
    tile: Option<(usize, usize)>,
    ctl: Control,
) -> Option<CameraImage> {
    let frame = Frame::of(sensor)?;
    let (w, h) = (frame.width, frame.height);
    let nb = marcher.column().n.len();
    let eye = frame.eye;
    let (y0, y1) = rows_of(h, tile);
    // Above waves, what the surface reflects (sky, glint) varies within a
    // pixel with the facets it covers, and costs little next to a march:
    // it gets SURFACE_SAMPLES more rays of its own.
    let above_waves = eye.z > 0.0 && !marcher.column().surface.is_flat();
    let side = (SURFACE_SAMPLES as f64).sqrt() as usize;
    let extra = if above_waves { side * side } else { 0 };
    let rows: Vec<Vec<f64>> = (y0..y1)
        .into_par_iter()
        .map(|y| {
            let mut row = vec![0.0; w * nb];
            if ctl.cancelled() {
                return row;
            }
            let mut px = vec![0.0; nb];
            for x in 0..w {
                if ctl.cancelled() {
                    break;
                }
                px.iter_mut().for_each(|v| *v = 0.0);
                let mut rng = Rng::new(seed ^ 0xCA3E_7A00, (y * w + x) as u64);
                let ray = |jx: f64, jy: f64| frame.ray(x as f64 + jx, y as f64 + jy);
                let all = samples as f64 + extra as f64;
                let weights = (1.0 / all, 1.0 / samples as f64);
                for _ in 0..samples {
                    let dir = ray(rng.next_f64(), rng.next_f64());
                    trace_view(eye, dir, marcher, lights, &mut rng, weights, &mut px, 0);
                }
                // The surface alone at more points of the pixel (strata of
                // a grid), each with the weight of one sample of all.
                for j in 0..extra {
                    let (i, k) = ((j % side) as f64, (j / side) as f64);
                    let dir = ray(
                        (i + rng.next_f64()) / side as f64,
                        (k + rng.next_f64()) / side as f64,
                    );
                    let weights = (1.0 / all, 0.0);
                    trace_view(eye, dir, marcher, lights, &mut rng, weights, &mut px, 0);
                }
                row[x * nb..(x + 1) * nb].copy_from_slice(&px);
            }
            ctl.advance(1);
            row
        })
        .collect();
    Some(CameraImage {
        width: w,
        height: y1 - y0,
        bands: nb,
        data: rows.concat(),
    })
}

/// Rays per pixel that see only what the surface reflects, above waves
/// (a square number: they are stratified on a grid over the pixel). Measured
/// on harbor.shoal (96², 550 nm): the reflected sky and glint had 24 %
/// per-pixel noise with 2 rays a pixel.
pub const SURFACE_SAMPLES: u32 = 16;

/// A pinhole camera's frame: where it is, its axes and its image plane.
/// The one definition of which direction a pixel sees, shared by the
/// renderer, the ENVI map of a nadir view and a detector's pixel solid
/// angle, so they cannot disagree.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub eye: DVec3,
    /// The view direction, and the image's right and up on the sky.
    pub fwd: DVec3,
    pub right: DVec3,
    pub up: DVec3,
    /// tan of half the horizontal field of view.
    pub tan_half: f64,
    pub width: usize,
    pub height: usize,
}

impl Frame {
    /// The frame of a camera sensor (None for a radiometer).
    pub fn of(sensor: &ir::Sensor) -> Option<Frame> {
        let ir::Sensor::Camera {
            fov_deg,
            resolution,
            ..
        } = sensor
        else {
            return None;
        };
        let [eye, right, up, fwd] = sensor.camera_axes()?;
        Some(Frame {
            eye,
            fwd,
            right,
            up,
            tan_half: (fov_deg.to_radians() / 2.0).tan(),
            width: resolution[0] as usize,
            height: resolution[1] as usize,
        })
    }

    /// Image-plane coordinates (u right, v up, at unit distance along the
    /// view) of the image point `x`, `y` pixels from the top-left corner.
    pub fn plane(&self, x: f64, y: f64) -> (f64, f64) {
        pinhole_plane(x, y, self.width, self.height, self.tan_half)
    }

    /// The unit direction the image point `x`, `y` sees.
    pub fn ray(&self, x: f64, y: f64) -> DVec3 {
        let (u, v) = self.plane(x, y);
        (self.fwd + self.right * u + self.up * v).normalize()
    }
}

/// [`Frame::plane`] for a `w` × `h` image whose horizontal half-width at
/// unit distance is `tan_half` (square pixels).
pub fn pinhole_plane(x: f64, y: f64, w: usize, h: usize, tan_half: f64) -> (f64, f64) {
    let aspect = h as f64 / w as f64;
    let u = (x / w as f64 * 2.0 - 1.0) * tan_half;
    let v = (1.0 - y / h as f64 * 2.0) * tan_half * aspect;
    (u, v)
}

/// Adds the radiance seen from `eye` along `dir` to `out`, what the surface
/// reflects (and the sky) × `weights.0`, the rest (the water, objects) ×
/// `weights.1`; a ray with `weights.1 == 0` looks only at the surface.
#[allow(clippy::too_many_arguments)]
fn trace_view(
    eye: DVec3,
    dir: DVec3,
    m: &dyn InWaterRadiance,
    lights: &Lights,
    rng: &mut Rng,
    (weight_surface, weight): (f64, f64),
    out: &mut [f64],
    depth: u32,
) {
    let nb = out.len();
    if eye.z > 0.0 {
        let t = if dir.z < 0.0 {
            -eye.z / dir.z
        } else {
            f64::INFINITY
        };
        // An object above the water in front of the surface (a pier), or a
        // lamp in the air (its glowing sphere).
        let solids = &m.column().solids;
        let object = (solids.top_z > 0.0)
            .then(|| solids.object_hit(eye, dir, t.min(1e6)))
            .flatten();
        let reach = object.as_ref().map_or(t.min(1e6), |h| h.t);
        if let Some(lamp) = nearest_air_lamp(lights, eye, dir, reach) {
            lamp.add_radiance(dir, weight_surface, out);
            return;
        }
        if let Some(h) = object {
            if weight <= 0.0 {
                return;
            }
            let mut l = vec![0.0; nb];
            m.solid_radiance(eye + dir * h.t, &h, rng, &mut l);
            for b in 0..nb {
                out[b] += weight * l[b];
            }
            return;
        }
        if dir.z >= 0.0 {
            lights.add_radiance(dir, weight_surface, out);
            return;
        }
        // Hit the mean surface: reflect and refract about the local facet.
        let hit = eye + dir * t;
        let n_mean = m.column().n.iter().sum::<f64>() / nb as f64;
        let c = m
            .column()
            .surface
            .cross(hit.x, hit.y, dir, n_mean, rng.next_2d());
        let rough = !m.column().surface.is_flat();
        if c.weight <= 0.0 {
            return;
        }
        if let Some(refl) = c.reflected {
            // The sky, an object or (on a mirror) a lamp in the water.
            let seen = (solids.top_z > 0.0)
                .then(|| solids.object_hit(hit + refl * 1e-6, refl, 1e6))
                .flatten();
            let reach = seen.as_ref().map_or(1e6, |h| h.t);
            let mirrored_lamp = (!rough)
                .then(|| nearest_air_lamp(lights, hit + refl * 1e-6, refl, reach))
                .flatten();
            if let Some(lamp) = mirrored_lamp {
                lamp.add_radiance(refl, weight_surface * c.weight * c.reflectance, out);
            }
            match seen.filter(|_| mirrored_lamp.is_none()) {
                Some(_) if weight <= 0.0 => {}
                Some(h) => {
                    let mut l = vec![0.0; nb];
                    m.solid_radiance(hit + refl * (1e-6 + h.t), &h, rng, &mut l);
                    for b in 0..nb {
                        out[b] += weight * c.weight * c.reflectance * l[b];
                    }
                }
                None if mirrored_lamp.is_some() => {}
                None if rough => lights.add_diffuse_radiance(
                    refl,
                    weight_surface * c.weight * c.reflectance,
                    out,
                ),
                None => lights.add_radiance(refl, weight_surface * c.weight * c.reflectance, out),
            }
        }
        // On a rough surface the sun's glint comes by next-event estimation
        // (a sampled facet would find the 0.5° disk only by rare chance).
        if rough && let Some(sun) = lights.disk() {
            let to_sun = sun.toward();
            let g = m.column().surface.glint(hit.x, hit.y, dir, to_sun, n_mean);
            let shaded = solids.top_z > 0.0 && solids.object_hit(hit, to_sun, 1e6).is_some();
            if g > 0.0 && !shaded {
                let omega = sun.solid_angle();
                for b in 0..nb {
                    out[b] += weight_surface * g * sun.radiance[b] * omega;
                }
            }
        }
        // So does each lamp's in the air: a small sphere that sampled
        // facets would find as rarely as the sun.
        if rough {
            for lamp in lights.lamps().filter(|l| !l.in_water()) {
                lamp.add_glint(m.column(), hit, dir, n_mean, weight_surface, out);
            }
        }
        if let Some(tdir) = c.transmitted.filter(|_| weight > 0.0) {
            // One march for all bands with the mean index (the spread of n
            // over the visible changes the angle by < 0.3°).
            let under = DVec3::new(hit.x, hit.y, -1e-9);
            let mut water = vec![0.0; nb];
            trace_view(
                under,
                tdir,
                m,
                lights,
                rng,
                (1.0, 1.0),
                &mut water,
                depth + 1,
            );
            for b in 0..nb {
                let n = m.column().n[b];
                out[b] += weight * c.weight * (1.0 - c.reflectance) * water[b] / (n * n);
            }
        }
        return;
    }
    // In water.
    let r = m.march(eye, dir, rng);
    for b in 0..nb {
        out[b] += weight * r.radiance[b];
    }
    if let Some((p, d)) = r.at_surface {
        if depth > 4 {
            return;
        }
        let n_mean = m.column().n.iter().sum::<f64>() / nb as f64;
        let surface = &m.column().surface;
        // Through sub-grid facets the sun's disk comes by next-event
        // estimation (a sampled facet would refract the ray into the 0.5°
        // disk only by rare chance: the bright specks of a diver's view).
        // A ray deflected in the forward peak leaves the disk out: the sun's
        // next-event estimate in the march has the full phase function.
        let sun = lights
            .disk()
            .filter(|_| surface.subgrid_sigma2 > 0.0 && !r.disk_by_next_event);
        if let Some(sun) = sun {
            let to_sun = sun.toward();
            let g = surface.sun_through(p.x, p.y, d, to_sun, n_mean);
            let solids = &m.column().solids;
            let shaded = solids.top_z > 0.0 && solids.object_hit(p, to_sun, 1e6).is_some();
            if g > 0.0 && !shaded {
                let omega = sun.solid_angle();
                for b in 0..nb {
                    out[b] += weight * r.transmittance[b] * g * sun.radiance[b] * omega;
                }
            }
        }
        let c = surface.cross(p.x, p.y, d, n_mean, rng.next_2d());
        if c.weight <= 0.0 {
            return;
        }
        // Sky through Snell's window (radiance × T × n²).
        if let Some(out_dir) = c.transmitted {
            let mut s = vec![0.0; nb];
            if sun.is_some() || r.disk_by_next_event {
                lights.add_diffuse_radiance(out_dir, 1.0, &mut s);
            } else {
                lights.add_radiance(out_dir, 1.0, &mut s);
            }
            for b in 0..nb {
                let n = m.column().n[b];
                out[b] +=
                    weight * c.weight * r.transmittance[b] * (1.0 - c.reflectance) * n * n * s[b];
            }
        }
        // Internal reflection (total beyond the critical angle).
        if let Some(refl) = c.reflected {
            let mut below = vec![0.0; nb];
            trace_view(
                DVec3::new(p.x, p.y, -1e-9),
                refl,
                m,
                lights,
                rng,
                (1.0, 1.0),
                &mut below,
                depth + 1,
            );
            for b in 0..nb {
                out[b] += weight * c.weight * r.transmittance[b] * c.reflectance * below[b];
            }
        }
    }
}

/// The nearest lamp in the air that a ray from `from` along `dir` meets
/// within `reach`.
fn nearest_air_lamp(lights: &Lights, from: DVec3, dir: DVec3, reach: f64) -> Option<&Lamp> {
    lights
        .lamps()
        .filter(|l| !l.in_water())
        .filter_map(|l| l.hit(from, dir, reach).map(|t| (t, l)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, l)| l)
}
