//! The engine's layering, checked by the compiler's test run rather than
//! kept by convention: the GPU-free modules (`kinect`, `volume`, `mesh`,
//! `edit`, `reference`) name nothing from `ash`, `gpu-allocator` or
//! `ash-window`, nor from `crate::gpu` or `crate::render` (directly, in a
//! `crate::{…}` group, or through `super::` up to the crate root). The
//! reference is the GPU's accuracy oracle, and the others are tested without
//! a device, so an import that crosses the line fails here, naming the file
//! and line.
//!
//! The scan reads the source with comments and string literals blanked, and
//! resolves `super::` against the file's place in the module tree (a file
//! `a/b.rs` or `a/b/mod.rs` is two levels deep). An inline module (`mod
//! tests { … }`) is one level deeper than its file; the scan does not see
//! that, so there a `super::` chain one level short of the root would be
//! flagged too: none of these modules has a child called `gpu` or `render`.

use std::path::{Path, PathBuf};

/// The modules that must stay free of GPU code.
const GPU_FREE: [&str; 6] = ["kinect", "volume", "mesh", "edit", "reference", "fuzz"];

/// Crates only GPU code may name.
const GPU_CRATES: [&str; 3] = ["ash", "gpu_allocator", "ash_window"];

/// The engine's modules that hold GPU code.
const GPU_MODULES: [&str; 2] = ["gpu", "render"];

#[test]
fn gpu_free_modules_import_no_gpu_code() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut found = Vec::new();
    let mut files = 0;
    for module in GPU_FREE {
        for file in rust_files(&src.join(module)) {
            files += 1;
            found.extend(violations(&src, &file, &GPU_MODULES, &GPU_CRATES));
        }
    }
    assert!(files >= GPU_FREE.len(), "found only {files} files under {}", src.display());
    assert!(
        found.is_empty(),
        "GPU-free modules ({}) may not use {} or crate::{{{}}}:\n{}",
        GPU_FREE.join(", "),
        GPU_CRATES.join(", "),
        GPU_MODULES.join(", "),
        found.join("\n")
    );
}

#[test]
fn gpu_imports_nothing_from_kiosk() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let found: Vec<String> =
        rust_files(&src.join("gpu")).iter().flat_map(|file| violations(&src, file, &["kiosk"], &[])).collect();
    assert!(found.is_empty(), "gpu/ sits below kiosk/ and may not use crate::kiosk:\n{}", found.join("\n"));
}

#[test]
fn the_scan_sees_every_form_and_nothing_else() {
    let bad = [
        "use ash::vk;",
        "use ash;",
        "extern crate ash;",
        "let x = ::ash::vk::Format::R8_UNORM;",
        "use gpu_allocator::vulkan::Allocator;",
        "fn f(w: &ash_window::Surface) {}",
        "use crate::gpu::Context;",
        "use crate::render::{Renderer, Frame};",
        "let r = crate::render::Renderer::new();",
        "use crate::{scene::Scene, gpu};",
        "use crate::{\n    volume::Volume,\n    render::Renderer,\n};",
        "use super::super::gpu::Context;",
        "use super::super::{mesh::Mesh, render};",
        "use super::super::super::render::Renderer;",
    ];
    for text in bad {
        let hits = scan(text, 2, &GPU_MODULES, &GPU_CRATES);
        assert_eq!(hits.len(), 1, "{text:?}: {hits:?}");
    }
    assert_eq!(scan("\n\nuse crate::{\n    volume::Volume,\n    render::Renderer,\n};", 2, &GPU_MODULES, &[])[0].0, 5);
    let good = [
        "use std::hash::{Hash, Hasher};",
        "use crate::scene::Shape; // not crate::gpu",
        "/* use crate::render::Renderer; */ use crate::mesh::Mesh;",
        "/// Nothing from `ash` or `crate::gpu` here.\nfn f() {}",
        "let s = \"crate::gpu::Context\"; let t = r#\"ash::vk\"#;",
        "let c = '\\''; fn g<'a>(x: &'a str) -> &'a str { x }",
        "use super::render;",
        "use super::super::reference::render;",
        "use crate::{reference::render, edit::render_edited};",
        "let flash = x.ash + self::gpu_count;",
        "use crate::kiosk::layout::Rect;",
    ];
    for text in good {
        let hits = scan(text, 2, &GPU_MODULES, &GPU_CRATES);
        assert!(hits.is_empty(), "{text:?}: {hits:?}");
    }
    assert_eq!(scan("pub use crate::kiosk::layout::Rect;", 2, &["kiosk"], &[]).len(), 1);
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        for entry in entries {
            let path = entry.unwrap_or_else(|e| panic!("{}: {e}", d.display())).path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// `file`'s forbidden names as "path:line: what (the line)".
fn violations(src: &Path, file: &Path, modules: &[&str], crates: &[&str]) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let rel = file.strip_prefix(src).unwrap_or(file);
    let dirs = rel.components().count() - 1;
    let depth = if rel.file_name().is_some_and(|n| n == "mod.rs") { dirs } else { dirs + 1 };
    scan(&text, depth, modules, crates)
        .into_iter()
        .map(|(line, what)| {
            let source = text.lines().nth(line - 1).unwrap_or("").trim();
            format!("src/{}:{line}: {what} ({source})", rel.display())
        })
        .collect()
}

/// One token of Rust source: an identifier, `::`, or another punctuation
/// character, with its 1-based line.
#[derive(Debug, PartialEq)]
enum Token<'a> {
    Ident(&'a str),
    Path,
    Punct(char),
}

/// The names from `crates` used as a path root, and the crate modules in
/// `modules` reached from `crate::` or from `depth` or more `super::`s, as
/// (line, what).
fn scan(text: &str, depth: usize, modules: &[&str], crates: &[&str]) -> Vec<(usize, String)> {
    let code = blank_comments_and_strings(text);
    let tokens = tokens(&code);
    let mut found = Vec::new();
    let ident = |i: usize| match tokens.get(i) {
        Some((_, Token::Ident(s))) => Some(*s),
        _ => None,
    };
    let is = |i: usize, t: Token| tokens.get(i).is_some_and(|(_, x)| *x == t);
    for (i, (line, token)) in tokens.iter().enumerate() {
        let Token::Ident(name) = token else { continue };
        let after_path = i > 0 && is(i - 1, Token::Path);
        let after_dot = i > 0 && is(i - 1, Token::Punct('.'));
        if crates.contains(name) && !after_dot {
            let root = !after_path || i < 2 || !matches!(tokens[i - 2].1, Token::Ident(_));
            let used = is(i + 1, Token::Path) || matches!(i.checked_sub(1).and_then(ident), Some("use" | "crate"));
            if root && used {
                found.push((*line, format!("names the crate `{name}`")));
            }
        }
        // A path from the crate root: `crate::` or enough `super::`s.
        let start = match *name {
            "crate" if !after_path => Some(i + 1),
            "super" if !after_path => {
                let mut j = i;
                let mut supers = 0;
                while ident(j) == Some("super") && is(j + 1, Token::Path) {
                    supers += 1;
                    j += 2;
                }
                (supers >= depth && supers > 0).then_some(j - 1)
            }
            _ => None,
        };
        let Some(path) = start.filter(|&p| is(p, Token::Path)) else { continue };
        for (at, segment) in first_segments(&tokens, path + 1) {
            if modules.contains(&segment) {
                found.push((at, format!("reaches `crate::{segment}`")));
            }
        }
    }
    found
}

/// The first segment of the path at `i`, or of each element of the
/// `{ … }` group there, with their lines.
fn first_segments<'a>(tokens: &[(usize, Token<'a>)], i: usize) -> Vec<(usize, &'a str)> {
    match tokens.get(i) {
        Some((line, Token::Ident(s))) => vec![(*line, *s)],
        Some((_, Token::Punct('{'))) => {
            let mut out = Vec::new();
            let mut nesting = 0;
            let mut element_start = true;
            for (line, t) in &tokens[i + 1..] {
                match t {
                    Token::Punct('{') => nesting += 1,
                    Token::Punct('}') if nesting == 0 => break,
                    Token::Punct('}') => nesting -= 1,
                    Token::Punct(',') if nesting == 0 => {
                        element_start = true;
                        continue;
                    }
                    Token::Ident(s) if nesting == 0 && element_start => out.push((*line, *s)),
                    _ => {}
                }
                element_start = false;
            }
            out
        }
        _ => Vec::new(),
    }
}

fn tokens(text: &str) -> Vec<(usize, Token<'_>)> {
    let mut out = Vec::new();
    let mut line = 1;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c == b'\n' {
            line += 1;
            i += 1;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push((line, Token::Ident(&text[start..i])));
        } else if c.is_ascii_digit() {
            // A number, suffix included (`1u32`), is no identifier.
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
        } else if c == b':' && bytes.get(i + 1) == Some(&b':') {
            out.push((line, Token::Path));
            i += 2;
        } else {
            if c.is_ascii_punctuation() {
                out.push((line, Token::Punct(c as char)));
            }
            i += 1;
        }
    }
    out
}

/// `text` with comments, string and character literals replaced by spaces,
/// newlines kept, so tokens keep their lines.
fn blank_comments_and_strings(text: &str) -> String {
    let chars: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, c: char| out.push(if c == '\n' { '\n' } else { ' ' });
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let next = chars.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut nesting = 0;
            while i < chars.len() {
                if chars[i] == '/' && chars.get(i + 1) == Some(&'*') {
                    nesting += 1;
                    i += 2;
                } else if chars[i] == '*' && chars.get(i + 1) == Some(&'/') {
                    nesting -= 1;
                    i += 2;
                    if nesting == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && raw_string_prefix(i, &chars) {
            // A raw string: r"…" or r#…#"…"#…#, or the same after b.
            let hashes = chars[i + 1..].iter().take_while(|&&h| h == '#').count();
            if chars.get(i + 1 + hashes) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            i += 2 + hashes;
            while i < chars.len() {
                if chars[i] == '"' && chars[i + 1..].iter().take(hashes).filter(|&&h| h == '#').count() == hashes {
                    i += 1 + hashes;
                    break;
                }
                blank(&mut out, chars[i]);
                i += 1;
            }
        } else if c == '"' {
            i += 1;
            while i < chars.len() && chars[i] != '"' {
                if chars[i] == '\\' {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
                if i < chars.len() {
                    blank(&mut out, chars[i]);
                    i += 1;
                }
            }
            i += 1;
        } else if c == '\'' {
            // A character literal ('x', '\n', '\''), or else a lifetime's quote.
            let end = if next == Some('\\') {
                chars.get(i + 3..).unwrap_or(&[]).iter().position(|&q| q == '\'').map(|p| i + 4 + p)
            } else {
                (chars.get(i + 2) == Some(&'\'')).then_some(i + 3)
            };
            i = end.unwrap_or(i + 1);
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// Whether the `r` at `i` starts a raw string literal rather than ending
/// an identifier: nothing of an identifier before it, or a lone `b`.
fn raw_string_prefix(i: usize, chars: &[char]) -> bool {
    let ident = |j: Option<usize>| j.and_then(|j| chars.get(j)).is_some_and(|c| c.is_alphanumeric() || *c == '_');
    !ident(i.checked_sub(1)) || (chars[i - 1] == 'b' && !ident(i.checked_sub(2)))
}
