//! WGSL programs, composed from files that say what they import.
//!
//! WGSL has no `#include`. Each `.wgsl` file under `src/` is embedded by the build script
//! (`build.rs`) under its file name, and a file names what it needs in lines of the form
//!
//! ```text
//! // #import frame
//! // #import billboard_basis
//! ```
//!
//! [`compose`] puts every import (recursively, each file once) in front of the file that
//! asked for it, so a technique's WGSL lives in the technique's folder and nothing here
//! lists shader files. The composed [`Program`] remembers which file each of its lines came
//! from, so a naga error in it can name the file and line ([`Program::locate`]).
//! `tests/wgsl.rs` composes and validates every program, and reads their constants and
//! uniform layouts back against the Rust side.

/// One embedded WGSL file.
#[derive(Debug, Clone, Copy)]
pub struct WgslFile {
    /// Its file stem, the name `// #import` uses (unique across `src/`).
    pub name: &'static str,
    /// Its path in the repository (`src/techniques/bump/bump.wgsl`).
    pub path: &'static str,
    /// Its text.
    pub text: &'static str,
}

/// Every `.wgsl` file under `src/`, in path order.
pub const FILES: &[WgslFile] = include!(concat!(env!("OUT_DIR"), "/wgsl_files.rs"));

/// The file named `name` (its stem).
pub fn file(name: &str) -> Option<&'static WgslFile> {
    FILES.iter().find(|f| f.name == name)
}

/// The names a file imports, in order.
pub fn imports(text: &str) -> impl Iterator<Item = &str> {
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("// #import "))
        .map(str::trim)
}

/// A composed program: its source and where each of its lines came from.
#[derive(Debug, Clone)]
pub struct Program {
    /// The entry file's name.
    pub name: &'static str,
    /// The WGSL handed to the compiler.
    pub source: String,
    /// (first line in `source`, 1-based; the file) for each file, in order.
    pieces: Vec<(usize, &'static WgslFile)>,
}

impl Program {
    /// The file and line (1-based) that line `line` of [`Program::source`] came from.
    pub fn locate(&self, line: usize) -> Option<(&'static str, usize)> {
        let (first, file) = self.pieces.iter().rev().find(|(first, _)| *first <= line)?;
        let within = line - first + 1;
        (within <= file.text.lines().count()).then_some((file.path, within))
    }

    /// The files this program is made of, imports first.
    pub fn files(&self) -> impl Iterator<Item = &'static WgslFile> + '_ {
        self.pieces.iter().map(|(_, f)| *f)
    }
}

/// Composes the program whose entry file is named `entry`: its imports, depth first and
/// each once, then the file itself. Fails on an unknown name or an import cycle.
pub fn compose(entry: &str) -> Result<Program, String> {
    fn visit(
        name: &str,
        from: &str,
        stack: &mut Vec<&'static str>,
        order: &mut Vec<&'static WgslFile>,
    ) -> Result<(), String> {
        let Some(file) = file(name) else {
            return Err(format!(
                "{from}: imports `{name}`, but no WGSL file has that name"
            ));
        };
        if order.iter().any(|f| f.name == file.name) {
            return Ok(());
        }
        if stack.contains(&file.name) {
            return Err(format!(
                "{}: import cycle {} -> {}",
                file.path,
                stack.join(" -> "),
                file.name
            ));
        }
        stack.push(file.name);
        for import in imports(file.text) {
            visit(import, file.path, stack, order)?;
        }
        stack.pop();
        order.push(file);
        Ok(())
    }
    let mut order = Vec::new();
    visit(entry, "compose", &mut Vec::new(), &mut order)?;
    let mut source = String::new();
    let mut pieces = Vec::new();
    let mut line = 1;
    for file in &order {
        pieces.push((line, *file));
        source.push_str(file.text);
        if !file.text.ends_with('\n') {
            source.push('\n');
        }
        line += file.text.lines().count();
    }
    Ok(Program {
        name: order.last().map_or("", |f| f.name),
        source,
        pieces,
    })
}

/// The composed source of `entry`. The files are part of the binary and `tests/wgsl.rs`
/// composes every program, so a failure here is a defect of the build, not of input.
pub fn source(entry: &str) -> String {
    match compose(entry) {
        Ok(p) => p.source,
        Err(e) => panic!("WGSL composition: {e}"),
    }
}

/// Whether a file is a program (it has an entry point) rather than a library.
pub fn is_program(file: &WgslFile) -> bool {
    ["@vertex", "@fragment", "@compute"]
        .iter()
        .any(|stage| file.text.contains(stage))
}

/// Every program in the crate, composed.
pub fn programs() -> Vec<Program> {
    FILES
        .iter()
        .filter(|f| is_program(f))
        .filter_map(|f| compose(f.name).ok())
        .collect()
}

/// Compiles the program whose entry file is `entry` (its stem) into a labelled module.
pub fn module(device: &wgpu::Device, label: &str, entry: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source(entry).into()),
    })
}

/// Reading composed programs back with naga (unit tests only; naga is a dev-dependency).
#[cfg(test)]
pub(crate) mod layout {
    /// The size naga's layouter gives struct `name` of program `entry`: the size a buffer
    /// bound to it must have, which each `#[repr(C)]` twin is tested against.
    pub fn struct_size(entry: &str, name: &str) -> usize {
        let source = super::source(entry);
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&source, entry)));
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layouts");
        let (handle, _) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("{entry} declares no struct {name}"));
        layouter[handle].size as usize
    }

    /// Program `entry` parsed, and the expression that initialises its module-scope
    /// `const name`.
    fn parsed_constant(entry: &str, name: &str) -> (naga::Module, naga::Handle<naga::Expression>) {
        let source = super::source(entry);
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&source, entry)));
        let init = module
            .constants
            .iter()
            .find(|(_, c)| c.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("{entry} declares no const {name}"))
            .1
            .init;
        (module, init)
    }

    /// The value of module-scope `const name` of program `entry` (a scalar literal).
    pub fn constant(entry: &str, name: &str) -> f64 {
        let (module, init) = parsed_constant(entry, name);
        match module.global_expressions[init] {
            naga::Expression::Literal(naga::Literal::U32(v)) => f64::from(v),
            naga::Expression::Literal(naga::Literal::I32(v)) => f64::from(v),
            naga::Expression::Literal(naga::Literal::F32(v)) => f64::from(v),
            ref other => panic!("{entry}: const {name} is not a literal: {other:?}"),
        }
    }

    /// The value of module-scope `const name` of program `entry`, an array of `vec2f`.
    pub fn vec2_array(entry: &str, name: &str) -> Vec<[f32; 2]> {
        let (module, init) = parsed_constant(entry, name);
        let scalar = |h: naga::Handle<naga::Expression>| match module.global_expressions[h] {
            naga::Expression::Literal(naga::Literal::F32(v)) => v,
            ref other => panic!("{entry}: {name}: not an f32 literal: {other:?}"),
        };
        let naga::Expression::Compose { ref components, .. } = module.global_expressions[init]
        else {
            panic!("{entry}: const {name} is not an array");
        };
        components
            .iter()
            .map(|&v| match module.global_expressions[v] {
                naga::Expression::Compose { ref components, .. } => {
                    [scalar(components[0]), scalar(components[1])]
                }
                ref other => panic!("{entry}: {name}: not a vec2f: {other:?}"),
            })
            .collect()
    }

    /// Asserts that each `(struct, Rust size)` of program `entry` has naga's size.
    pub fn assert_sizes(entry: &str, structs: &[(&str, usize)]) {
        for (name, rust) in structs {
            assert_eq!(
                struct_size(entry, name),
                *rust,
                "{entry}: WGSL struct {name} vs its Rust twin"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_program_composes_and_lines_map_back_to_their_files() {
        for f in FILES.iter().filter(|f| is_program(f)) {
            let p = compose(f.name).unwrap_or_else(|e| panic!("{e}"));
            for (i, line) in p.source.lines().enumerate() {
                let (path, n) = p.locate(i + 1).expect("every line has a file");
                let file = FILES.iter().find(|f| f.path == path).expect("a known file");
                assert_eq!(file.text.lines().nth(n - 1), Some(line), "{path}:{n}");
            }
        }
    }

    #[test]
    fn unknown_imports_are_named() {
        let e = visit_unknown();
        assert!(e.contains("no WGSL file has that name"), "{e}");
    }

    fn visit_unknown() -> String {
        compose("no_such_file").expect_err("unknown")
    }
}
