//! Results per sensor band: what an instrument with its own spectral
//! response ([`ir::Response`]) would read, from the simulation bands.
//!
//! Why weights over the simulated bands: the transport is spectral, so a
//! sensor band is a weighted sum of the simulated ones (weights ∝ ∫R dλ
//! over each simulated band, normalised to 1), exact for whatever the
//! simulation grid resolves; a grid finer than the sensor's is the usual
//! case. Ratios (Rrs, nLw) are formed from the sensor-band Lw and Ed, as an
//! instrument forms them, not as weighted ratios.

use crate::scene::ir;
use serde::Serialize;
use std::collections::BTreeMap;

/// A radiometer's values per sensor band (`sensor_bands` in its JSON).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SensorBands {
    pub names: Vec<String>,
    /// Response-weighted mean wavelength of each band, nm.
    pub center_nm: Vec<f64>,
    /// Each band's FWHM (Gaussian) or equivalent width, nm.
    pub width_nm: Vec<f64>,
    /// quantity → [depth][sensor band]
    pub quantities: BTreeMap<String, Vec<Vec<f64>>>,
    pub stderr: BTreeMap<String, Vec<Vec<f64>>>,
    /// quantity → [sensor band], just above the surface.
    pub above_surface: BTreeMap<String, Vec<f64>>,
    pub above_surface_stderr: BTreeMap<String, Vec<f64>>,
}

/// The sensor-band values of `quantities`, `above_surface` (with Rrs and
/// nLw re-formed from the band Lw and Ed; F0 per simulation band).
pub fn sensor_bands(
    resp: &ir::Response,
    quantities: &BTreeMap<String, Vec<Vec<f64>>>,
    stderr: &BTreeMap<String, Vec<Vec<f64>>>,
    above: &BTreeMap<String, Vec<f64>>,
    above_err: &BTreeMap<String, Vec<f64>>,
    solar_f0: &[Option<f64>],
) -> SensorBands {
    let profile = |m: &BTreeMap<String, Vec<Vec<f64>>>, err: bool| {
        m.iter()
            .map(|(k, rows)| {
                let per: Vec<Vec<f64>> = rows
                    .iter()
                    .map(|r| {
                        if err {
                            resp.apply_stderr(r)
                        } else {
                            resp.apply(r)
                        }
                    })
                    .collect();
                (k.clone(), per)
            })
            .collect::<BTreeMap<_, _>>()
    };
    let ratios = ["Rrs", "nLw"];
    let mut a: BTreeMap<String, Vec<f64>> = above
        .iter()
        .filter(|(k, _)| !ratios.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), resp.apply(v)))
        .collect();
    let mut ae: BTreeMap<String, Vec<f64>> = above_err
        .iter()
        .filter(|(k, _)| !ratios.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), resp.apply_stderr(v)))
        .collect();
    if above.contains_key("Rrs")
        && let (Some(lw), Some(lwe), Some(ed)) = (a.get("Lw"), ae.get("Lw"), a.get("Ed"))
        && ed.iter().all(|e| *e > 0.0)
    {
        let rrs: Vec<f64> = lw.iter().zip(ed).map(|(l, e)| l / e).collect();
        let rrs_e: Vec<f64> = lwe.iter().zip(ed).map(|(l, e)| l / e).collect();
        let f0: Option<Vec<f64>> = solar_f0.iter().copied().collect();
        if above.contains_key("nLw")
            && let Some(f0) = f0
        {
            let f0 = resp.apply(&f0);
            let times = |v: &[f64]| v.iter().zip(&f0).map(|(x, f)| x * f).collect::<Vec<_>>();
            a.insert("nLw".into(), times(&rrs));
            ae.insert("nLw".into(), times(&rrs_e));
        }
        a.insert("Rrs".into(), rrs);
        ae.insert("Rrs".into(), rrs_e);
    }
    SensorBands {
        names: resp.bands.iter().map(|b| b.name.clone()).collect(),
        center_nm: resp.bands.iter().map(|b| b.center_nm).collect(),
        width_nm: resp.bands.iter().map(|b| b.width_nm).collect(),
        quantities: profile(quantities, false),
        stderr: profile(stderr, true),
        above_surface: a,
        above_surface_stderr: ae,
    }
}
