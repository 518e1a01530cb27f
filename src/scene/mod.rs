//! The scene graph (IR) and the effects plan.
pub mod asc;
pub mod ir;
pub mod plan;

/// Compiles a scene from source text for unit tests, failing the test with
/// the diagnostics if it does not compile.
#[cfg(test)]
pub(crate) fn compile_for_test(src: &str) -> ir::Scene {
    let c = crate::compile_source("t", src, None, &crate::NoFiles, &[]);
    assert!(!c.has_errors(), "{}", c.render_diagnostics());
    c.scene.unwrap()
}
