//! A user-tabulated sky: the horizontal irradiance Shoal derives from the
//! quads must equal an independent quadrature of the table.

#[test]
fn tabulated_sky_irradiance_matches_independent_quadrature() {
    let src = "import std.water\ntable my_sky(zenith: deg) -> (r: 1) { 0 1.0  45 0.8  80 0.6  90 0.5 }\nbands 550 nm\n\
               sky { radiance = std.sky.tabulated(my_sky.r, 0.05 W/m^2/sr/nm) }\n\
               medium m { base = water.slab(a = 0.1 /m, b = 0.1 /m) }\nsensor p = radiometer { depths = [0 m] measure = [Ed, Eu] }\nrender { photons = 2000 }";
    let c = shoal::compile_source("sky", src, None, &shoal::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    let out = shoal::render::render(&c.scene.unwrap(), &Default::default()).unwrap();
    let got = out.radiometers[0].above_surface["Ed"][0];
    // E = 2π L0 ∫ R(θ) cos θ sin θ dθ, midpoint rule on the piecewise-linear table.
    let pts = [(0.0, 1.0), (45.0, 0.8), (80.0, 0.6), (90.0, 0.5)];
    let r = |t: f64| {
        let w = pts.windows(2).find(|w| t >= w[0].0 && t <= w[1].0).unwrap();
        w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0)
    };
    let n = 200_000;
    let h = 90.0 / n as f64;
    let s: f64 = (0..n)
        .map(|i| {
            let t = (i as f64 + 0.5) * h;
            r(t) * t.to_radians().cos() * t.to_radians().sin() * h.to_radians()
        })
        .sum();
    let expect = std::f64::consts::TAU * 0.05 * s;
    assert!((got / expect - 1.0).abs() < 1e-6, "{got} vs {expect}");
}
