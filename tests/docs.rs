//! The docs as tests: every command in a ```` ```console ```` block of README.md and docs/*.md runs
//! as written, and where the block quotes its output, the output must match.
//!
//! A block is a list of `$ command` lines (a trailing ` \` continues a command on the next line),
//! each followed by the output it quotes, if any: every quoted line must appear in what the
//! command printed (stdout, then stderr), in order, with `...` standing for any text. A command
//! runs with `bash -c` in a scratch directory holding the repository's `problems/`, `scripts/`
//! and `python/` (so `out/...` paths land in the scratch directory, never in the checkout), with
//! the built `towcable` first on PATH (what `cargo install --path .` gives a user), and the
//! commands of one file run in order, so a later one can read an earlier one's output.
//! `cargo run --release -- ARGS` runs as `towcable ARGS` (cargo has already built it, and a
//! nested cargo would wait on this test's own build lock).
//!
//! An HTML comment on the line before a block changes how the whole block runs:
//! - `<!-- docs-test: smaller FROM => TO; ... -->`: a long command runs at a smaller size in the
//!   test (each FROM replaced by TO), the rest of it as written;
//! - `<!-- docs-test: exit N -->`: every command of the block must exit with N (default 0);
//! - `<!-- docs-test: skip REASON -->`: not run (benchmarks, the tests themselves, peers from
//!   PyPI), and the reason says what runs it instead.
//!
//! Commands written in prose (inline code) are templates (`towcable plan PROBLEM --out DIR`) or
//! must also appear in a tested block: a concrete one that does not is reported.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::Scratch;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every docs/*.md, sorted.
fn doc_files() -> Vec<PathBuf> {
    let mut files = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .expect("docs/ is in the repository")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

#[derive(Debug, Default, Clone)]
struct Directive {
    skip: Option<String>,
    exit: i32,
    smaller: Vec<(String, String)>,
}

fn parse_directive(line: &str, at: &str) -> Option<Directive> {
    let body = line.trim().strip_prefix("<!--")?.strip_suffix("-->")?.trim().strip_prefix("docs-test:")?.trim();
    let mut d = Directive::default();
    if let Some(reason) = body.strip_prefix("skip") {
        assert!(!reason.trim().is_empty(), "{at}: a skipped block says why");
        d.skip = Some(reason.trim().to_string());
    } else if let Some(code) = body.strip_prefix("exit") {
        d.exit = code.trim().parse().unwrap_or_else(|_| panic!("{at}: `exit N`, got `{body}`"));
    } else if let Some(list) = body.strip_prefix("smaller") {
        for pair in list.split(';').filter(|p| !p.trim().is_empty()) {
            let (from, to) =
                pair.split_once("=>").unwrap_or_else(|| panic!("{at}: `smaller FROM => TO`, got `{pair}`"));
            d.smaller.push((from.trim().to_string(), to.trim().to_string()));
        }
    } else {
        panic!("{at}: unknown docs-test directive `{body}` (skip, exit or smaller)");
    }
    Some(d)
}

#[derive(Debug, Clone)]
struct Example {
    /// `file:line` of the command.
    at: String,
    /// `file:line` of its block's fence.
    block: String,
    command: String,
    expected: Vec<String>,
    directive: Directive,
}

/// The commands of every console block of one markdown text, in order.
fn console_examples(text: &str, file: &str) -> Vec<Example> {
    let lines: Vec<&str> = text.lines().collect();
    let mut examples = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        let fence = lines[k].trim_start();
        if !fence.starts_with("```") {
            k += 1;
            continue;
        }
        let info = fence.trim_start_matches('`').trim();
        let directive =
            (k > 0).then(|| parse_directive(lines[k - 1], &format!("{file}:{k}"))).flatten().unwrap_or_default();
        let start = k;
        k += 1;
        let mut block = Vec::new();
        while k < lines.len() && !lines[k].trim_start().starts_with("```") {
            block.push((k + 1, lines[k].trim_start()));
            k += 1;
        }
        k += 1;
        if info != "console" {
            continue;
        }
        assert!(!block.is_empty(), "{file}:{}: an empty console block", start + 1);
        let mut j = 0;
        while j < block.len() {
            let (line, text) = block[j];
            let Some(first) = text.strip_prefix("$ ") else {
                panic!("{file}:{line}: a console block starts with a `$ ` command, got `{text}`");
            };
            let mut command = first.to_string();
            j += 1;
            while command.ends_with('\\') && j < block.len() {
                command.pop();
                command.push(' ');
                command.push_str(block[j].1.trim());
                j += 1;
            }
            let mut expected = Vec::new();
            while j < block.len() && !block[j].1.starts_with("$ ") {
                if !block[j].1.trim().is_empty() {
                    expected.push(block[j].1.trim().to_string());
                }
                j += 1;
            }
            examples.push(Example {
                at: format!("{file}:{line}"),
                block: format!("{file}:{}", start + 1),
                command: command.split_whitespace().collect::<Vec<_>>().join(" "),
                expected,
                directive: directive.clone(),
            });
        }
    }
    examples
}

/// Whether `line` matches `pattern`, where `...` stands for any text.
fn line_matches(pattern: &str, line: &str) -> bool {
    let mut rest = line;
    for piece in pattern.split("...").map(str::trim).filter(|p| !p.is_empty()) {
        match rest.find(piece) {
            Some(at) => rest = &rest[at + piece.len()..],
            None => return false,
        }
    }
    true
}

/// The quoted lines not found in order in `output`.
fn unmatched(expected: &[String], output: &str) -> Vec<String> {
    let lines: Vec<&str> = output.lines().collect();
    let mut at = 0;
    let mut missing = Vec::new();
    for pattern in expected.iter().filter(|p| p.as_str() != "...") {
        match lines[at..].iter().position(|l| line_matches(pattern, l)) {
            Some(k) => at += k + 1,
            None => missing.push(pattern.clone()),
        }
    }
    missing
}

/// A scratch directory (removed when dropped) holding links to the repository's inputs.
fn scratch_with_inputs(name: &str) -> Scratch {
    let dir = Scratch::new(&format!("docs-{name}"));
    for input in ["problems", "scripts", "python"] {
        std::os::unix::fs::symlink(root().join(input), dir.join(input)).expect("link");
    }
    dir
}

/// What the command runs in the test: `cargo run --release --` is the built binary.
/// `cargo run --release --example NAME` is the example cargo built beside the binary.
fn as_run(e: &Example) -> String {
    let mut command = e.command.replace("cargo run --release -- ", "towcable ");
    if let Some(rest) = command.strip_prefix("cargo run --release --example ") {
        let (name, args) = rest.split_once(' ').unwrap_or((rest, ""));
        let bin = PathBuf::from(env!("CARGO_BIN_EXE_towcable"));
        let example = bin.parent().expect("the binary's directory").join("examples").join(name);
        command = format!("{} {args}", example.display()).trim_end().to_string();
    }
    for (from, to) in &e.directive.smaller {
        command = command.replace(from.as_str(), to);
    }
    command
}

/// Every `smaller FROM => TO` of a block applies to at least one of its commands.
fn check_smaller(examples: &[Example]) -> Vec<String> {
    let mut unused = BTreeSet::new();
    for e in examples {
        for (from, _) in &e.directive.smaller {
            if !examples.iter().any(|x| x.block == e.block && x.command.contains(from.as_str())) {
                unused.insert(format!("{}: `smaller {from} => ...`: no command of the block holds `{from}`", e.block));
            }
        }
    }
    unused.into_iter().collect()
}

/// Runs one file's examples in order; returns the failures, each said in full.
fn run_file(file: &Path) -> Vec<String> {
    let name = file.strip_prefix(root()).unwrap_or(file).display().to_string();
    let text = std::fs::read_to_string(file).expect("doc file");
    let examples = console_examples(&text, &name);
    if examples.iter().all(|e| e.directive.skip.is_some()) {
        return vec![];
    }
    let scratch = scratch_with_inputs(&name.replace(['/', '.'], "-"));
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_towcable"));
    let path = format!(
        "{}:{}",
        bin.parent().expect("the binary's directory").display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut failures = check_smaller(&examples);
    for e in &examples {
        if e.directive.skip.is_some() {
            continue;
        }
        let command = as_run(e);
        let out = Command::new("bash")
            .arg("-c")
            .arg(&command)
            .current_dir(scratch.path())
            .env("PATH", &path)
            .env("TOWCABLE_REPO", root())
            .output()
            .expect("bash runs");
        let printed = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        let code = out.status.code().unwrap_or(-1);
        let tail: Vec<&str> = printed.lines().rev().take(15).collect::<Vec<_>>().into_iter().rev().collect();
        if code != e.directive.exit {
            failures.push(format!(
                "{}: `{command}` exited with {code}, the docs expect {}; it printed (last lines):\n{}",
                e.at,
                e.directive.exit,
                tail.join("\n")
            ));
            continue;
        }
        let missing = unmatched(&e.expected, &printed);
        if !missing.is_empty() {
            failures.push(format!(
                "{}: `{command}` did not print the quoted lines\n  {}\nit printed (last lines):\n{}",
                e.at,
                missing.join("\n  "),
                tail.join("\n")
            ));
        }
    }
    failures
}

#[test]
fn every_console_block_runs_as_written() {
    let files = doc_files();
    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = files.iter().map(|f| s.spawn(move || run_file(f))).collect();
        handles.into_iter().flat_map(|h| h.join().expect("a doc file's runner panicked")).collect()
    });
    assert!(failures.is_empty(), "{} documented command(s) failed:\n\n{}", failures.len(), failures.join("\n\n"));
}

/// Inline code spans of a markdown text outside fenced blocks, with their line numbers.
fn inline_spans(text: &str) -> Vec<(usize, String)> {
    let mut spans = Vec::new();
    let mut fenced = false;
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut parts = line.split('`');
        parts.next();
        while let (Some(code), Some(_)) = (parts.next(), parts.next()) {
            spans.push((n + 1, code.to_string()));
        }
    }
    spans
}

/// A command in prose that names a file to run on and nothing to fill in: a placeholder is an
/// upper-case word (`PROBLEM`, `problems/NAME.json`), `...`, an option in `[...]` or a choice
/// `a|b`.
fn is_concrete_command(code: &str) -> bool {
    let words: Vec<&str> = code.split_whitespace().collect();
    let placeholder = |w: &str| {
        w.contains("...")
            || w.contains('[')
            || w.contains('|')
            || w.split(|c: char| !c.is_ascii_alphanumeric()).any(|t| {
                t.len() >= 3
                    && t.chars().all(|c| c.is_ascii_uppercase() || c.is_ascii_digit())
                    && t.chars().any(|c| c.is_ascii_uppercase())
            })
    };
    let names_a_file = words.iter().skip(1).any(|w| w.contains('/') || w.ends_with(".json"));
    words.first() == Some(&"towcable") && names_a_file && !words.iter().any(|w| placeholder(w))
}

#[test]
fn commands_in_prose_are_templates_or_tested() {
    let mut tested = BTreeSet::new();
    let mut concrete = Vec::new();
    for file in doc_files() {
        let name = file.strip_prefix(root()).unwrap_or(&file).display().to_string();
        let text = std::fs::read_to_string(&file).expect("doc file");
        for e in console_examples(&text, &name) {
            if e.directive.skip.is_none() {
                tested.insert(e.command.replace("cargo run --release -- ", "towcable "));
            }
        }
        for (line, code) in inline_spans(&text) {
            if is_concrete_command(&code) {
                concrete.push((format!("{name}:{line}"), code.split_whitespace().collect::<Vec<_>>().join(" ")));
            }
        }
    }
    let untested: Vec<String> =
        concrete.into_iter().filter(|(_, c)| !tested.contains(c)).map(|(at, c)| format!("{at}: `{c}`")).collect();
    assert!(
        untested.is_empty(),
        "commands in prose that no console block runs (put them in one, or write them as templates):\n{}",
        untested.join("\n")
    );
}

#[test]
fn the_harness_reads_blocks_directives_and_outputs() {
    let text = "text\n<!-- docs-test: smaller --runs 200 => --runs 4 -->\n```console\n$ towcable a \\\n  --runs 200\nfirst ... line\n...\nlast\n$ towcable b\n```\n```json\n{}\n```\n<!-- docs-test: exit 1 -->\n```console\n$ towcable c\n```\n";
    let e = console_examples(text, "t.md");
    assert_eq!(e.len(), 3);
    assert_eq!(e[0].command, "towcable a --runs 200");
    assert_eq!(as_run(&e[0]), "towcable a --runs 4");
    assert_eq!(e[0].expected, ["first ... line", "...", "last"]);
    assert_eq!(e[0].at, "t.md:4");
    assert!(e[1].expected.is_empty());
    assert_eq!(e[2].directive.exit, 1);
    assert!(unmatched(&e[0].expected, "x\nfirst and a line\nmore\nlast\n").is_empty());
    assert_eq!(unmatched(&e[0].expected, "last\nfirst line\n"), ["last"]);
    assert!(!line_matches("a ... b", "b then a"));
    assert!(is_concrete_command("towcable plan problems/line-turn.json --out out/x"));
    assert!(!is_concrete_command("towcable plan PROBLEM --out DIR"));
    assert!(!is_concrete_command("towcable plan"));
    assert!(!is_concrete_command("towcable study merge"));
    assert!(!is_concrete_command("towcable study reduced problems/NAME.json"));
    let block = "<!-- docs-test: smaller --nowhere => x -->\n```console\n$ towcable a\n```\n";
    assert_eq!(check_smaller(&console_examples(block, "s.md")).len(), 1);
}

/// The sections (## and ###) of a markdown text: heading line number, heading, text.
fn sections(text: &str) -> Vec<(usize, String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let heads: Vec<usize> =
        (0..lines.len()).filter(|&i| lines[i].starts_with("## ") || lines[i].starts_with("### ")).collect();
    heads
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let end = heads.get(k + 1).copied().unwrap_or(lines.len());
            (h + 1, lines[h].to_string(), lines[h..end].join("\n"))
        })
        .collect()
}

/// A measured figure: a number with decimals in s, m or % (a time, a depth, a ratio).
fn quotes_a_measurement(text: &str) -> bool {
    let words: Vec<&str> = text.split_whitespace().collect();
    words.windows(2).any(|w| {
        let unit = w[1].trim_end_matches([',', '.', ';', ')', ':']);
        let number = w[0].trim_start_matches('(');
        matches!(unit, "s" | "m" | "%") && number.contains('.') && number.parse::<f64>().is_ok()
    })
}

/// Names the commit its figures were measured at (`commit 1a2b3c4`), or its generator.
fn is_dated(text: &str) -> bool {
    let words: Vec<&str> = text.split_whitespace().collect();
    text.contains("Generated by")
        || words.windows(2).any(|w| {
            let hash = w[1].trim_end_matches([',', '.', ';', ')', '*']);
            w[0] == "commit" && hash.len() >= 7 && hash.chars().all(|c| c.is_ascii_hexdigit())
        })
}

#[test]
fn measured_figures_name_their_commit_or_their_generator() {
    let mut undated = Vec::new();
    // docs/accuracy.md's figures are its generator's, which names its commit.
    let accuracy = std::fs::read_to_string(root().join("docs/accuracy.md")).expect("doc file");
    let generated = accuracy.lines().find(|l| l.starts_with("Generated by")).unwrap_or_default();
    assert!(is_dated(generated), "docs/accuracy.md: the generated part names its commit: {generated}");
    for name in ["docs/performance.md", "docs/problems.md", "docs/python.md"] {
        let text = std::fs::read_to_string(root().join(name)).expect("doc file");
        for (line, heading, body) in sections(&text) {
            if quotes_a_measurement(&body) && !is_dated(&body) {
                undated.push(format!("{name}:{line}: {heading}"));
            }
        }
    }
    assert!(
        undated.is_empty(),
        "sections quoting measured figures without the commit they were measured at (or their generator):\n{}",
        undated.join("\n")
    );
    assert!(quotes_a_measurement("took 1299.9 s, then") && !quotes_a_measurement("3 m/s and 100 segments"));
    assert!(is_dated("as of commit c77b034 (2026-12-15).") && !is_dated("the commit before"));
}
