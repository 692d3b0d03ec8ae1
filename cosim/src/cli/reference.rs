//! The docs that cannot drift from the programs: the CLI reference (`docs/cli.md`) generated
//! from the clap definitions, and the check that every command line the docs show parses.
//! Each program's own tests call these with its `Cli`; `cargo xtask docs` rewrites the reference.

use std::path::{Path, PathBuf};

/// The environment variable that makes a program's reference test write its part of
/// `docs/cli.md` instead of comparing it (`cargo xtask docs` sets it).
pub const WRITE: &str = "WRITE_CLI_REFERENCE";

/// A table cell: one line, with `|` escaped.
fn cell(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ").replace('|', "\\|")
}

/// The reference of `cmd` and its visible subcommands, in Markdown.
pub fn markdown(cmd: &clap::Command) -> String {
    let mut cmd = cmd.clone();
    cmd.build();
    let mut out = String::new();
    let name = cmd.get_name().to_string();
    if let Some(about) = cmd.get_about() {
        out.push_str(&format!("{about}\n\n"));
    }
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set() && s.get_name() != "help") {
        out.push_str(&format!("### `{name} {}`\n\n", sub.get_name()));
        if let Some(about) = sub.get_long_about().or_else(|| sub.get_about()) {
            out.push_str(&format!("{about}\n\n"));
        }
        let usage = sub.clone().render_usage().to_string();
        let usage = usage.trim_start_matches("Usage: ").trim();
        out.push_str(&format!("```text\n{usage}\n```\n\n"));
        let args: Vec<&clap::Arg> = sub.get_arguments().filter(|a| !a.is_hide_set() && a.get_id() != "help").collect();
        if args.is_empty() {
            continue;
        }
        out.push_str("| flag | what | default |\n| --- | --- | --- |\n");
        for a in args {
            let takes_value = a.get_action().takes_values();
            let value = a.get_value_names().map_or_else(|| a.get_id().as_str().to_uppercase(), |n| n[0].to_string());
            let flag = match a.get_long() {
                Some(long) if takes_value => format!("--{long} <{value}>"),
                Some(long) => format!("--{long}"),
                None => format!("<{value}>…"),
            };
            let mut what = a.get_long_help().or_else(|| a.get_help()).map(|h| h.to_string()).unwrap_or_default();
            if !what.is_empty() && !what.ends_with('.') {
                what.push('.');
            }
            let values: Vec<String> = a
                .get_possible_values()
                .iter()
                .filter(|v| !v.is_hide_set())
                .map(|v| format!("`{}`", v.get_name()))
                .collect();
            if !values.is_empty() {
                what.push_str(&format!(" One of: {}.", values.join(", ")));
            }
            if a.is_required_set() {
                what.push_str(" Required.");
            }
            let default: Vec<String> = match takes_value {
                true => a.get_default_values().iter().map(|v| format!("`{}`", v.to_string_lossy())).collect(),
                false => Vec::new(),
            };
            out.push_str(&format!("| `{}` | {} | {} |\n", flag, cell(&what), default.join(", ")));
        }
        out.push('\n');
    }
    out
}

/// The lines `<!-- NAME:begin -->` and `<!-- NAME:end -->` that hold a program's part.
fn markers(name: &str) -> (String, String) {
    (format!("<!-- {name}:begin -->\n"), format!("<!-- {name}:end -->\n"))
}

/// Compares `cmd`'s part of the reference file `path` with the generated one, or writes it when
/// [`WRITE`] is set. The error says what differs and how to mend it.
pub fn check_or_write(cmd: &clap::Command, path: &Path) -> Result<(), String> {
    let name = cmd.get_name().to_string();
    let (begin, end) = markers(&name);
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) else {
        return Err(format!("{} has no `{}` … `{}` lines", path.display(), begin.trim(), end.trim()));
    };
    let current = &text[b + begin.len()..e];
    let generated = markdown(cmd);
    if std::env::var_os(WRITE).is_some() {
        let new = format!("{}{begin}{generated}{}", &text[..b], &text[e..]);
        return std::fs::write(path, new).map_err(|e| format!("{}: {e}", path.display()));
    }
    match current == generated {
        true => Ok(()),
        false => Err(format!("{}: the `{name}` part is out of date: run `cargo xtask docs`", path.display())),
    }
}

/// The Markdown files a user reads: the README, CONTRIBUTING.md, `docs/` and the examples'.
pub fn markdown_files(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md"), root.join("CONTRIBUTING.md")];
    let mut dirs = vec![root.join("docs"), root.join("examples")];
    while let Some(dir) = dirs.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") && !p.ends_with("docs/cli.md") {
                files.push(p);
            }
        }
    }
    files.retain(|f| f.exists());
    files
}

/// The words of a shell line, quotes taken off (enough for the docs' lines: no escapes).
fn words(line: &str) -> Vec<String> {
    line.split_whitespace().map(|w| w.trim_matches(|c| c == '\'' || c == '"').to_string()).collect()
}

/// Each line of `text` with its number and whether it is inside a code block (the fences
/// themselves are left out).
fn lines_with_blocks(text: &str) -> Vec<(usize, &str, bool)> {
    let mut in_block = false;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_block = !in_block;
        } else {
            out.push((i + 1, line, in_block));
        }
    }
    out
}

/// Every command of `program` in the code blocks of `text`: (line number, its words, the
/// program's name first). A comment after ` #` is left out, and `a && b` is two commands.
pub fn code_block_commands(text: &str, program: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    for (n, line, _) in lines_with_blocks(text).into_iter().filter(|l| l.2) {
        let line = line.split(" #").next().unwrap_or("");
        for command in line.split("&&") {
            let mut w = words(command);
            let Some(first) = w.first() else { continue };
            if first == program || first.ends_with(&format!("/{program}")) {
                w[0] = program.to_string();
                out.push((n, w));
            }
        }
    }
    out
}

/// Every inline code span of `text` that starts with `program` and a word: (line number, its
/// words). Such a span may hold placeholders for values (`--delay S`), so only its flags are
/// checked ([`unknown_flags`]).
pub fn inline_commands(text: &str, program: &str) -> Vec<(usize, Vec<String>)> {
    let mut out = Vec::new();
    for (n, line, _) in lines_with_blocks(text).into_iter().filter(|l| !l.2) {
        for (k, span) in line.split('`').enumerate() {
            let w = words(span);
            // `cosim …` names the program, not a command line.
            let placeholder = w.get(1).is_some_and(|s| s == "…" || s == "...");
            if k % 2 == 1 && w.len() >= 2 && w[0] == program && !placeholder {
                out.push((n, w));
            }
        }
    }
    out
}

/// The flags of `words` (`cosim run --delay S …`) that its subcommand does not take.
pub fn unknown_flags(cmd: &clap::Command, words: &[String]) -> Vec<String> {
    let Some(sub) = words.get(1).and_then(|s| cmd.find_subcommand(s)) else {
        return words.get(1).map(|s| format!("subcommand `{s}`")).into_iter().collect();
    };
    let takes = |long: &str| {
        sub.get_arguments()
            .any(|a| a.get_long() == Some(long) || a.get_all_aliases().is_some_and(|al| al.contains(&long)))
            || long == "help"
    };
    words[2..]
        .iter()
        .filter_map(|w| w.strip_prefix("--"))
        .map(|f| f.split('=').next().unwrap_or(f))
        .filter(|f| !f.is_empty() && !takes(f))
        .map(|f| format!("--{f}"))
        .collect()
}

/// Every problem of the docs under `root` with the program `P`: a code-block line that its
/// parser refuses, an inline span with a flag its subcommand does not take. Each names its file
/// and line. A line that asks for the help is one that parses.
pub fn docs_problems<P: clap::Parser>(root: &Path) -> Vec<String> {
    let cmd = P::command();
    let program = cmd.get_name().to_string();
    let mut problems = Vec::new();
    for file in markdown_files(root) {
        let text = std::fs::read_to_string(&file).unwrap_or_default();
        let shown = file.strip_prefix(root).unwrap_or(&file).display().to_string();
        for (line, words) in code_block_commands(&text, &program) {
            match P::try_parse_from(&words) {
                Err(e) if e.kind() != clap::error::ErrorKind::DisplayHelp => {
                    let why = e.to_string().lines().next().unwrap_or_default().to_string();
                    problems.push(format!("{shown}:{line}: `{}`: {why}", words.join(" ")));
                }
                _ => {}
            }
        }
        for (line, words) in inline_commands(&text, &program) {
            for bad in unknown_flags(&cmd, &words) {
                problems.push(format!("{shown}:{line}: `{}` does not take {bad}", words[..2].join(" ")));
            }
        }
    }
    problems
}

/// The checks every program's own tests make of the docs under `root`: its part of
/// `docs/cli.md` is current (or is written, with [`WRITE`]), and every line the docs show parses.
pub fn check_program_docs<P: clap::Parser>(root: &Path) -> Result<(), String> {
    check_or_write(&P::command(), &root.join("docs/cli.md"))?;
    let problems = docs_problems::<P>(root);
    match problems.is_empty() {
        true => Ok(()),
        false => Err(problems.join("\n")),
    }
}

/// Every relative link and image of the docs under `root` whose file is not there: its file,
/// line and target. Web addresses and anchors within a page are not checked.
pub fn broken_links(root: &Path) -> Vec<String> {
    let mut broken = Vec::new();
    for file in markdown_files(root).into_iter().chain([root.join("docs/cli.md")]) {
        let text = std::fs::read_to_string(&file).unwrap_or_default();
        let dir = file.parent().unwrap_or(root);
        for (i, line) in text.lines().enumerate() {
            for piece in line.split("](").skip(1) {
                let Some(target) = piece.split(')').next() else { continue };
                let target = target.split('#').next().unwrap_or("");
                let external = ["http://", "https://", "mailto:"].iter().any(|p| target.starts_with(p));
                if !target.is_empty() && !external && !dir.join(target).exists() {
                    let shown = file.strip_prefix(root).unwrap_or(&file).display().to_string();
                    broken.push(format!("{shown}:{}: {target}", i + 1));
                }
            }
        }
    }
    broken
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_found_in_code_blocks_and_spans() {
        let text =
            "a `cosim run --delay S` b\n```sh\ncargo xtask fmus && target/release/cosim run --sigma 0 # note\n```\n";
        assert_eq!(
            code_block_commands(text, "cosim"),
            vec![(3, vec!["cosim".into(), "run".into(), "--sigma".into(), "0".into()])]
        );
        assert_eq!(
            inline_commands(text, "cosim"),
            vec![(1, vec!["cosim".into(), "run".into(), "--delay".into(), "S".into()])]
        );
    }
}
