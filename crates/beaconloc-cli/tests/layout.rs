//! The layout rules of issue 12 that a reader cannot see at a glance:
//! no function in the workspace's sources is longer than about 120 lines
//! unless a comment above it says why (a line starting `// Long because`
//! or `/// Long because` within the five lines above `fn`), and the core
//! never imports the simulator to localize.

use std::path::{Path, PathBuf};

const MAX_FN_LINES: usize = 120;

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn crates_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn all_sources() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(crates_dir()).unwrap().flatten() {
        let src = e.path().join("src");
        if src.is_dir() {
            sources(&src, &mut files);
        }
    }
    files.sort();
    files
}

/// The code of a line without its comment and string contents, for brace counting.
fn code_of(line: &str) -> String {
    let mut out = String::new();
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => in_str = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_str = true,
            '\'' => {
                // A char literal such as '{' (lifetimes have no closing quote nearby).
                let rest: String = chars.clone().take(3).collect();
                if rest.len() >= 2 && (rest.as_bytes()[1] == b'\'' || (rest.starts_with('\\') && rest.as_bytes()[2] == b'\'')) {
                    let skip = if rest.starts_with('\\') { 3 } else { 2 };
                    for _ in 0..skip {
                        chars.next();
                    }
                }
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => out.push(c),
        }
    }
    out
}

/// `(name, first line, length)` of every function with a body in `text`.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let code = code_of(line);
        let t = code.trim_start();
        let Some(at) = t.find("fn ") else { continue };
        let head = &t[..at];
        let is_item = head.split_whitespace().all(|w| matches!(w, "pub" | "const" | "async" | "unsafe" | "extern") || w.starts_with("pub("));
        if !is_item || t.trim_end().ends_with(';') {
            continue;
        }
        let name: String = t[at + 3..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        let (mut depth, mut started) = (0i64, false);
        for (j, l) in lines.iter().enumerate().skip(i) {
            let c = code_of(l);
            if !started && c.contains(';') && !c.contains('{') {
                break; // a declaration without a body
            }
            depth += c.matches('{').count() as i64 - c.matches('}').count() as i64;
            started |= c.contains('{');
            if started && depth <= 0 {
                found.push((name.clone(), i + 1, j - i + 1));
                break;
            }
        }
    }
    found
}

fn has_reason(text: &str, first_line: usize) -> bool {
    let lines: Vec<&str> = text.lines().collect();
    lines[first_line.saturating_sub(6)..first_line - 1].iter().any(|l| {
        let t = l.trim_start();
        t.starts_with("// Long because") || t.starts_with("/// Long because")
    })
}

#[test]
fn no_function_is_longer_than_120_lines_without_a_reason() {
    let mut long = Vec::new();
    let files = all_sources();
    assert!(files.len() > 50, "found only {} source files under {}", files.len(), crates_dir().display());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (name, line, len) in functions(&text) {
            if len > MAX_FN_LINES && !has_reason(&text, line) {
                long.push(format!("{}:{line} fn {name}: {len} lines", f.display()));
            }
        }
    }
    assert!(long.is_empty(), "functions over {MAX_FN_LINES} lines without a `// Long because` comment:\n{}", long.join("\n"));
}

#[test]
fn the_function_scanner_measures_what_it_should() {
    let text = "fn a() {\n    let s = \"}\";\n    let c = '{';\n}\n\npub(crate) fn b(x: u8) -> u8\n{\n    // }\n    x\n}\nfn decl();\n";
    assert_eq!(functions(text), vec![("a".to_string(), 1, 4), ("b".to_string(), 6, 5)]);
    let long = format!("// Long because: one table.\nfn t() {{\n{}}}\n", "    x();\n".repeat(130));
    let f = functions(&long);
    assert_eq!(f[0].2, 132);
    assert!(has_reason(&long, f[0].1));
}

#[test]
fn the_core_localizes_without_the_simulator() {
    let core = crates_dir().join("beaconloc/src");
    let mut files = Vec::new();
    sources(&core, &mut files);
    // Tests inside the core may simulate data to localize on: only the code
    // before a file's `#[cfg(test)]` counts.
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| !f.starts_with(core.join("sim")))
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            let code = text.split("#[cfg(test)]").next().unwrap_or("");
            code.lines().any(|l| !l.trim_start().starts_with("//") && code_of(l).contains("crate::sim"))
        })
        .map(|f| f.display().to_string())
        .collect();
    assert!(offenders.is_empty(), "the localizers import the simulator: {offenders:?}");
}
