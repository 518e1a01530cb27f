//! Questions an editor asks about a name in a scene: what is `water.sea`?
//! The answer comes from evaluating the name in the scene's own module,
//! the way the compiler would, so it cannot disagree with a compile.

use super::ast::Ident;
use super::eval::{Evaluator, FileResolver};
use super::span::Span;
use super::value::Value;
use std::path::PathBuf;

/// The type of the dotted name `path` (`["water", "sea"]`) as seen from the
/// top level of the scene `text` (its imports read through `resolver`
/// inside `dir`): "a water record", "a quantity in m", "a formula of λ".
/// None when the scene does not parse or the name is not defined there.
pub fn type_of(
    name: &str,
    text: &str,
    dir: Option<PathBuf>,
    resolver: &dyn FileResolver,
    path: &[&str],
) -> Option<String> {
    let (first, rest) = path.split_first()?;
    let mut ev = Evaluator::new(resolver);
    let main = ev.load_main(name, text, dir)?;
    let env = ev.module_env(main);
    let ident = |n: &str| Ident {
        name: n.to_string(),
        span: Span::default(),
    };
    let mut v: Value = ev.lookup(&ident(first), &env).ok()?;
    for seg in rest {
        v = ev.member(v, &ident(seg), Span::default()).ok()?;
    }
    Some(match &v {
        Value::Module(_) => "a module".to_string(),
        Value::Namespace(ns) => format!("the namespace `{ns}`"),
        other => other.type_name(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NoFiles;

    #[test]
    fn names_have_the_types_the_compiler_gives_them() {
        let text = "import std.water\nparam depth = 10 m\nlet k(λ) = 0.1 /m * (λ / 500 nm)\n";
        let ty = |p: &[&str]| type_of("t.shoal", text, None, &NoFiles, p);
        assert_eq!(ty(&["depth"]).as_deref(), Some("a quantity in m"));
        assert!(ty(&["k"]).unwrap().contains("λ"), "{:?}", ty(&["k"]));
        assert_eq!(ty(&["water"]).as_deref(), Some("a module"));
        assert!(ty(&["water", "sea"]).unwrap().contains("water"));
        assert_eq!(ty(&["nothing"]), None);
        assert_eq!(ty(&["water", "nothing"]), None);
    }
}
