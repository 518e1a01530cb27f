//! Module loading: the main file, imports (stdlib and files, each loaded
//! once), data files, and the params a run may override.

use super::*;

impl<'r> Evaluator<'r> {
    /// The bytes of a binary input, through the host's resolver.
    pub fn read_bytes(&self, path: &Path) -> Result<Vec<u8>, String> {
        self.resolver.read_bytes(path)
    }

    /// File names in `dir`, through the host's resolver (for suggestions).
    pub fn list_dir(&self, dir: &Path) -> Vec<String> {
        self.resolver.list_dir(dir)
    }

    /// Loads the main module from text. Returns its index.
    pub fn load_main(&mut self, name: &str, text: &str, dir: Option<PathBuf>) -> Option<usize> {
        let file = self.sources.add(name, text);
        self.files_read.push((name.to_string(), text.to_string()));
        match syntax::parse_module(text, file) {
            Ok(ast) => Some(self.register(name.to_string(), file, dir, ast)),
            Err(d) => {
                self.diags.push(d);
                None
            }
        }
    }

    /// Parses `--set NAME=EXPR` overrides. Each gets its own source file so
    /// diagnostics point into the override text.
    pub fn set_overrides(&mut self, overrides: &[(String, String)]) {
        for (name, text) in overrides {
            let file = self.sources.add(format!("--set {name}"), text.as_str());
            match syntax::parse_expr(text, file) {
                Ok(e) => {
                    self.overrides.insert(name.clone(), e);
                }
                Err(d) => self.diags.push(d),
            }
        }
    }

    /// Points diagnostics about an overridden param's value at the override:
    /// where a label marks a use of the param by name in the main file (the
    /// only file that sees the main module's params), the `--set` text
    /// becomes the primary label and the use a secondary one.
    pub fn blame_overrides(&mut self, main: usize) {
        let main_file = self.modules[main].file;
        for d in &mut self.diags.items {
            let Some(i) = d.labels.iter().position(|l| {
                l.span.file == main_file && self.overrides.contains_key(self.sources.slice(l.span))
            }) else {
                continue;
            };
            let name = self.sources.slice(d.labels[i].span).to_string();
            let at = self.overrides[&name].span;
            if d.labels.iter().any(|l| l.span.file == at.file) {
                continue;
            }
            let message =
                std::mem::replace(&mut d.labels[i].message, format!("`{name}` is used here"));
            d.labels.insert(
                0,
                crate::lang::diagnostics::Label {
                    span: at,
                    message: format!("{message} (given by `--set {name}`)"),
                },
            );
        }
    }

    /// Checks that every override names a param of the main module.
    pub fn check_override_names(&mut self, main: usize) {
        let params: Vec<String> = self.modules[main]
            .globals
            .iter()
            .filter(|(_, g)| matches!(g.decl, Decl::Param { .. }))
            .map(|(n, _)| n.clone())
            .collect();
        let unknown: Vec<(String, Span)> = self
            .overrides
            .iter()
            .filter(|(n, _)| !params.contains(n))
            .map(|(n, e)| (n.clone(), e.span))
            .collect();
        for (name, span) in unknown {
            let mut d = Diagnostic::error(
                "shoal::override::unknown",
                format!("`--set {name}`: the scene has no param `{name}`"),
                span,
                "this override",
            );
            d = match suggest(&name, params.iter().map(String::as_str)) {
                Some(s) => d.with_help(format!("did you mean `{s}`?")),
                None if params.is_empty() => d.with_help("the scene declares no params"),
                None => d.with_help(format!("the scene's params are: {}", params.join(", "))),
            };
            self.diags.push(d);
        }
    }

    pub(super) fn register(
        &mut self,
        key: String,
        file: FileId,
        dir: Option<PathBuf>,
        ast: Module,
    ) -> usize {
        let mut globals: BTreeMap<String, Global> = BTreeMap::new();
        let mut dups = Vec::new();
        for item in &ast.items {
            let entry = match item {
                Item::Param { name, value, .. } => Some((
                    name.clone(),
                    Decl::Param {
                        value: value.clone(),
                    },
                )),
                Item::Let {
                    name, vars, value, ..
                } => Some((
                    name.clone(),
                    Decl::Let {
                        vars: vars.clone(),
                        value: value.clone(),
                    },
                )),
                Item::Fn(f) => Some((f.name.clone(), Decl::Fn(f.clone()))),
                Item::Table(t) => Some((t.name.clone(), Decl::Table(t.clone()))),
                Item::Import {
                    target,
                    alias,
                    span,
                } => {
                    let name = match (alias, target) {
                        (Some(a), _) => Some(a.clone()),
                        (None, ImportTarget::Std(path)) => path.last().cloned(),
                        // A path with no file name (`""`, `"."`) still gets
                        // a (unusable) name, so it is loaded and refused
                        // like any other bad import rather than dropped.
                        (None, ImportTarget::File(p, s)) => Some(Ident {
                            name: Path::new(p).file_stem().map_or_else(
                                || format!("<import {p:?}>"),
                                |st| st.to_string_lossy().replace(['-', ' ', '.'], "_"),
                            ),
                            span: *s,
                        }),
                    };
                    name.map(|n| {
                        (
                            Ident {
                                name: n.name,
                                span: n.span.to(*span),
                            },
                            Decl::Import {
                                target: target.clone(),
                            },
                        )
                    })
                }
                Item::Block(_) => None,
            };
            if let Some((name, decl)) = entry {
                if let Some(prev) = globals.get(&name.name) {
                    dups.push(
                        Diagnostic::error(
                            "shoal::name::duplicate",
                            format!("`{}` is defined twice", name.name),
                            name.span,
                            "defined again here",
                        )
                        .with_label(prev.name_span, "first defined here")
                        .with_help("rename one of them"),
                    );
                    continue;
                }
                globals.insert(
                    name.name.clone(),
                    Global {
                        decl,
                        name_span: name.span,
                        slot: Slot::Pending,
                    },
                );
            }
        }
        for d in dups {
            self.diags.push(d);
        }
        self.modules.push(ModuleData {
            key,
            file,
            dir,
            ast,
            globals,
        });
        self.modules.len() - 1
    }

    /// Evaluates every definition of the main module, and every import of
    /// every module loaded on the way, so `check` reports mistakes in
    /// definitions the scene does not (yet) use.
    pub fn force_definitions(&mut self, main: usize) {
        let names: Vec<String> = self.modules[main].globals.keys().cloned().collect();
        for n in names {
            let _ = self.global(main, &n, Span::default());
        }
        let mut m = 0;
        while m < self.modules.len() {
            if m != main {
                let imports: Vec<String> = self.modules[m]
                    .globals
                    .iter()
                    .filter(|(_, g)| matches!(g.decl, Decl::Import { .. }))
                    .map(|(n, _)| n.clone())
                    .collect();
                for n in imports {
                    let _ = self.global(m, &n, Span::default());
                }
            }
            m += 1;
        }
    }

    /// The top-level scope of a module.
    pub fn module_env(&self, module: usize) -> Env {
        Rc::new(Scope {
            vars: BTreeMap::new(),
            parent: None,
            module,
        })
    }

    /// Names of a module's params (in source order of the map).
    pub fn param_names(&self, module: usize) -> Vec<String> {
        self.modules[module]
            .globals
            .iter()
            .filter(|(_, g)| matches!(g.decl, Decl::Param { .. }))
            .map(|(n, _)| n.clone())
            .collect()
    }

    /// The unit a param's default is written in (`param chl = 2 mg/m^3` →
    /// `mg/m^3`), to echo its value in the user's terms whatever `--set`
    /// gave: (the unit as written, the unit). None where the default is not
    /// a number with a unit.
    pub fn param_unit(&self, module: usize, name: &str) -> Option<(String, units::Unit)> {
        let g = self.modules[module].globals.get(name)?;
        let Decl::Param { value } = &g.decl else {
            return None;
        };
        let ExprKind::Number { unit: Some(u), .. } = &value.kind else {
            return None;
        };
        let unit = unit_from_expr(u).ok()?;
        let text = self
            .sources
            .get(u.span.file)
            .text
            .get(u.span.start..u.span.end)?;
        Some((text.split_whitespace().collect::<Vec<_>>().join(" "), unit))
    }

    /// Loads (or finds) the stdlib module `std.a.b`.
    pub(super) fn std_module(&mut self, key: &str, span: Span) -> R<usize> {
        if let Some(i) = self.modules.iter().position(|m| m.key == key) {
            return Ok(i);
        }
        let Some(text) = crate::lang::stdlib::source(key) else {
            return Err(Diagnostic::error(
                "shoal::import::unknown",
                format!("no stdlib module `{key}`"),
                span,
                "not found",
            )
            .with_help(
                match suggest(key, crate::lang::stdlib::MODULES.iter().map(|(k, _)| *k)) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("stdlib modules: {}", crate::lang::stdlib::module_list()),
                },
            )
            .into());
        };
        self.load_module(key.to_string(), text.to_string(), None, span)
    }

    pub(super) fn load_module(
        &mut self,
        key: String,
        text: String,
        dir: Option<PathBuf>,
        span: Span,
    ) -> R<usize> {
        if let Some(pos) = self.loading.iter().position(|(k, _)| *k == key) {
            let chain: Vec<String> = self.loading[pos..]
                .iter()
                .map(|(k, _)| k.clone())
                .chain([key.clone()])
                .collect();
            let mut d = Diagnostic::error(
                "shoal::import::cycle",
                format!("import cycle: {}", chain.join(" → ")),
                span,
                "this import closes the cycle",
            );
            for (_, s) in &self.loading[pos..] {
                d = d.with_label(*s, "imported here");
            }
            return Err(d
                .with_help("move the shared definitions into a third file both can import")
                .into());
        }
        let file = self.sources.add(key.clone(), text.as_str());
        let ast = syntax::parse_module(&text, file)?;
        let has_blocks = ast.items.iter().any(|i| matches!(i, Item::Block(_)));
        if has_blocks && dir.is_some() {
            let b = ast.items.iter().find_map(|i| {
                if let Item::Block(b) = i {
                    Some(b.keyword_span)
                } else {
                    None
                }
            });
            self.diags.push(
                Diagnostic::warning(
                    "shoal::import::blocks_ignored",
                    format!("scene blocks in the imported file `{key}` are ignored"),
                    b.unwrap_or(span),
                    "ignored",
                )
                .with_label(span, "imported here")
                .with_help(
                    "an imported file contributes its definitions (let, fn, table, param) only",
                ),
            );
        }
        let id = self.register(key.clone(), file, dir, ast);
        // Resolve this module's imports now, while it is on the loading
        // stack, so an import cycle is found however the names are used.
        self.loading.push((key, span));
        let imports: Vec<String> = self.modules[id]
            .globals
            .iter()
            .filter(|(_, g)| matches!(g.decl, Decl::Import { .. }))
            .map(|(n, _)| n.clone())
            .collect();
        let mut failed = false;
        for n in imports {
            failed |= self.global(id, &n, span).is_err();
        }
        self.loading.pop();
        if failed {
            return Err(Fail::Reported);
        }
        Ok(id)
    }

    pub(super) fn import(&mut self, module: usize, target: &ImportTarget, span: Span) -> R<Value> {
        match target {
            ImportTarget::Std(path) => {
                let key: Vec<&str> = path.iter().map(|i| i.name.as_str()).collect();
                let key = key.join(".");
                if key == "std" {
                    return Ok(Value::Namespace("std".into()));
                }
                if !key.starts_with("std.") {
                    return Err(Diagnostic::error(
                        "shoal::import::unknown",
                        format!("`{key}` is not a stdlib module"),
                        span,
                        "module paths start with `std.`",
                    )
                    .with_help(format!(
                        "to import a file, quote its path: import \"{key}.shoal\""
                    ))
                    .into());
                }
                if crate::lang::stdlib::source(&key).is_none()
                    && crate::lang::stdlib::is_namespace(&key)
                {
                    return Ok(Value::Namespace(key));
                }
                Ok(Value::Module(self.std_module(&key, span)?))
            }
            ImportTarget::File(p, pspan) => {
                // Only Shoal source is imported, so no other file (a password
                // list, a key) is ever read as one and echoed in a diagnostic.
                if Path::new(p).extension().is_none_or(|e| e != "shoal") {
                    return Err(Diagnostic::error(
                        "shoal::import::not_shoal",
                        format!("`{p}` is not a Shoal file: an import names a `.shoal` file"),
                        *pspan,
                        "not a .shoal file",
                    )
                    .with_help(
                        "data files are read by the function for their kind: \
                         bathymetry(\"….asc\") for grids, mesh(\"….glb\") for meshes",
                    )
                    .into());
                }
                let base = self.modules[module].dir.clone().unwrap_or_default();
                let full = base.join(p);
                let key = full.to_string_lossy().to_string();
                if let Some(i) = self.modules.iter().position(|m| m.key == key)
                    && self.loading.iter().all(|(k, _)| *k != key)
                {
                    return Ok(Value::Module(i));
                }
                let text = self.resolver.read(&full).map_err(|e| {
                    Diagnostic::error(
                        "shoal::import::file",
                        format!("cannot read `{p}`: {e}"),
                        *pspan,
                        "imported here",
                    )
                    .with_help(format!(
                        "paths are relative to the importing file (looked for {key})"
                    ))
                })?;
                self.files_read.push((key.clone(), text.clone()));
                Ok(Value::Module(self.load_module(
                    key,
                    text,
                    full.parent().map(Path::to_path_buf),
                    span,
                )?))
            }
        }
    }

    /// Reads a data file named by the scene (a bathymetry grid) through the
    /// host's resolver, recording it like an import so provenance hashes it
    /// and watch mode reloads on its change.
    pub fn read_data_file(&mut self, full: &Path) -> Result<String, String> {
        let text = self.resolver.read(full)?;
        self.files_read
            .push((full.to_string_lossy().to_string(), text.clone()));
        Ok(text)
    }

    /// Evaluates a global of a module by name (memoised).
    /// The value of `name` in the stdlib module `key` (loaded if need be),
    /// or None where it fails or is missing, with nothing said: for values
    /// the compiler attaches by itself (the solar spectrum behind nLw).
    pub fn std_value(&mut self, key: &str, name: &str, span: Span) -> Option<Value> {
        let said = self.diags.clone();
        let v = self
            .std_module(key, span)
            .ok()
            .and_then(|m| self.global(m, name, span).ok().flatten());
        self.diags = said;
        v
    }
}
