//! The standard library: Shoal modules embedded in the binary, so an
//! embedding host needs no files. Data tables live in `std.data.*`, generated
//! from the cited reference tables by `tools/gen_stdlib_tables.py`.

/// (module key, source text)
pub const MODULES: &[(&str, &str)] = &[
    ("std.water", include_str!("../../stdlib/water.shoal")),
    (
        "std.particles",
        include_str!("../../stdlib/particles.shoal"),
    ),
    ("std.solar", include_str!("../../stdlib/solar.shoal")),
    ("std.sky", include_str!("../../stdlib/sky.shoal")),
    ("std.bottoms", include_str!("../../stdlib/bottoms.shoal")),
    ("std.sensors", include_str!("../../stdlib/sensors.shoal")),
    ("std.lamps", include_str!("../../stdlib/lamps.shoal")),
    (
        "std.data.pope_fry_1997",
        include_str!("../../stdlib/data/pope_fry_1997.shoal"),
    ),
    (
        "std.data.smith_baker_1981",
        include_str!("../../stdlib/data/smith_baker_1981.shoal"),
    ),
    (
        "std.data.zhang_2009",
        include_str!("../../stdlib/data/zhang_2009.shoal"),
    ),
    (
        "std.data.petzold_1972",
        include_str!("../../stdlib/data/petzold_1972.shoal"),
    ),
    (
        "std.data.bricaud_1998",
        include_str!("../../stdlib/data/bricaud_1998.shoal"),
    ),
    (
        "std.data.thuillier_2003",
        include_str!("../../stdlib/data/thuillier_2003.shoal"),
    ),
    (
        "std.data.astm_g173",
        include_str!("../../stdlib/data/astm_g173.shoal"),
    ),
];

/// The source of a stdlib module.
pub fn source(key: &str) -> Option<&'static str> {
    MODULES.iter().find(|(k, _)| *k == key).map(|(_, s)| *s)
}

/// True when `key` is a namespace holding modules (`std`, `std.data`).
pub fn is_namespace(key: &str) -> bool {
    MODULES
        .iter()
        .any(|(k, _)| k.starts_with(&format!("{key}.")))
}

/// Direct children of a namespace.
pub fn children(ns: &str) -> Vec<String> {
    let prefix = format!("{ns}.");
    let mut out: Vec<String> = MODULES
        .iter()
        .filter_map(|(k, _)| k.strip_prefix(&prefix))
        .map(|rest| rest.split('.').next().unwrap_or(rest).to_string())
        .collect();
    out.dedup();
    out
}

/// Comma-separated module list for help lines.
pub fn module_list() -> String {
    MODULES
        .iter()
        .map(|(k, _)| *k)
        .filter(|k| !k.starts_with("std.data."))
        .collect::<Vec<_>>()
        .join(", ")
}
