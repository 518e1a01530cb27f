//! Image statistics shared by the camera tests.

use shoal::render::sensors::camera::CameraImage;
use shoal::render::{RenderOptions, render};
use shoal::scene::ir::Scene;

/// Per band, the mean over all pixels of `img`.
pub fn band_means(img: &CameraImage) -> Vec<f64> {
    let n = (img.width * img.height) as f64;
    (0..img.bands)
        .map(|b| img.data.iter().skip(b).step_by(img.bands).sum::<f64>() / n)
        .collect()
}

/// The first camera's image of `scene` rendered with `opts` at `seed`.
pub fn image(scene: &Scene, opts: &RenderOptions, seed: u64) -> CameraImage {
    let o = RenderOptions {
        seed: Some(seed),
        ..opts.clone()
    };
    render(scene, &o).unwrap().cameras.remove(0).1
}

/// The image means of renders at seeds 1..=`seeds` and the standard error
/// of their mean from their spread. For the photon map: its noise is shared
/// by neighbouring pixels (they gather the same photons), so per-pixel
/// differences would understate it.
pub fn seed_mean(scene: &Scene, opts: &RenderOptions, seeds: u64) -> (Vec<f64>, Vec<f64>) {
    let runs: Vec<Vec<f64>> = (1..=seeds)
        .map(|seed| band_means(&image(scene, opts, seed)))
        .collect();
    let k = seeds as f64;
    (0..runs[0].len())
        .map(|b| {
            let mean = runs.iter().map(|r| r[b]).sum::<f64>() / k;
            let var = runs.iter().map(|r| (r[b] - mean).powi(2)).sum::<f64>() / (k - 1.0);
            (mean, (var / k).sqrt())
        })
        .unzip()
}

/// Per band, the mean over seeds 1 and 2 of the image mean, and its standard
/// error from the per-pixel differences. For the path tracer, whose pixels
/// are independent.
pub fn paired_mean(scene: &Scene, opts: &RenderOptions) -> (Vec<f64>, Vec<f64>) {
    let (a, b) = (image(scene, opts, 1), image(scene, opts, 2));
    let (nb, n) = (a.bands, (a.width * a.height) as f64);
    (0..nb)
        .map(|band| {
            let px = |img: &CameraImage| -> Vec<f64> {
                img.data.iter().skip(band).step_by(nb).copied().collect()
            };
            let (pa, pb) = (px(&a), px(&b));
            let mean = pa.iter().chain(&pb).sum::<f64>() / (2.0 * n);
            let var: f64 = pa.iter().zip(&pb).map(|(x, y)| (x - y).powi(2) / 4.0).sum();
            (mean, var.sqrt() / n)
        })
        .unzip()
}
