//! Lists the built-in arms: every `arms/*.toml`, sorted by file name, into
//! `$OUT_DIR/builtin_arm_files.rs` as `BUILTIN_ARM_FILES: &[(file name, text)]`, each text an
//! `include_str!` of the file (src/arms.rs builds its registry from it).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn main() {
    let manifest_dir = std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let arms_dir = Path::new(&manifest_dir).join("arms");
    println!("cargo:rerun-if-changed={}", utf8(&arms_dir));

    let mut files: Vec<PathBuf> = std::fs::read_dir(&arms_dir)
        .unwrap_or_else(|error| panic!("reading {}: {error}", arms_dir.display()))
        .map(|entry| {
            entry
                .unwrap_or_else(|error| panic!("reading {}: {error}", arms_dir.display()))
                .path()
        })
        .filter(|path| path.is_file() && path.extension().is_some_and(|extension| extension == "toml"))
        .collect();
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    assert!(!files.is_empty(), "{} holds no arm file (*.toml)", arms_dir.display());

    let mut source = String::from("/// Every `arms/*.toml` (file name, text), sorted by file name (build.rs).\n");
    source.push_str("pub static BUILTIN_ARM_FILES: &[(&str, &str)] = &[\n");
    for path in &files {
        let path_text = utf8(path);
        println!("cargo:rerun-if-changed={path_text}");
        let file_name = utf8(Path::new(path.file_name().expect("a listed file has a name")));
        // `{:?}` writes a Rust string literal: quotes, backslashes and control characters escaped.
        writeln!(source, "    ({file_name:?}, include_str!({path_text:?})),").expect("writing to a String");
    }
    source.push_str("];\n");

    let out_dir = std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR");
    let out_file = Path::new(&out_dir).join("builtin_arm_files.rs");
    std::fs::write(&out_file, source).unwrap_or_else(|error| panic!("writing {}: {error}", out_file.display()));
}

/// The path as text: `include_str!` takes a string literal, which cannot hold non-UTF-8 bytes.
fn utf8(path: &Path) -> &str {
    path.to_str()
        .unwrap_or_else(|| panic!("arm file path {path:?} is not UTF-8: rename it (include_str! needs UTF-8 paths)"))
}
