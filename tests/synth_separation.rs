//! The concealed-effect generator (`synth/`, crate `remora-synth`) and the
//! tool share no code: neither depends on the other, and neither names the
//! other in its source. The benchmark of `remora diagnose` is only a proof
//! if the effects it hides are written independently of the candidates
//! that find them.

use std::path::Path;

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The dependency names of every `[...dependencies]` table of a manifest.
fn dependencies(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            in_deps = l
                .trim_matches(|c| c == '[' || c == ']')
                .ends_with("dependencies");
            continue;
        }
        if in_deps && !l.starts_with('#') {
            if let Some((name, _)) = l.split_once('=') {
                out.push(name.trim().to_string());
            }
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "vendor") {
                sources(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn the_generator_and_the_tool_do_not_link_each_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tool = dependencies(&read(&root.join("Cargo.toml")));
    assert!(
        !tool.is_empty(),
        "the manifest's dependencies were not read"
    );
    assert!(
        !tool.iter().any(|d| d.contains("synth")),
        "remora depends on the generator: {tool:?}"
    );
    let gen = dependencies(&read(&root.join("synth/Cargo.toml")));
    assert!(!gen.is_empty());
    assert!(
        !gen.iter().any(|d| d == "remora" || d.starts_with("remora")),
        "the generator depends on remora: {gen:?}"
    );
    let mut files = Vec::new();
    sources(&root.join("synth/src"), &mut files);
    assert!(!files.is_empty());
    for f in &files {
        let s = read(f);
        assert!(
            !s.contains("remora::") && !s.contains("use remora"),
            "{} uses remora's code",
            f.display()
        );
        assert!(
            !s.contains("#[path"),
            "{} includes a file by path",
            f.display()
        );
    }
    let mut files = Vec::new();
    sources(&root.join("src"), &mut files);
    for f in &files {
        let s = read(f);
        assert!(
            !s.contains("remora_synth") && !s.contains("synth/src"),
            "{} uses the generator's code",
            f.display()
        );
    }
}
