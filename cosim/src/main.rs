//! `cosim`: run the Delphin2 depth/pitch MPC closed loop, sweep noise levels, or regenerate
//! the paper's figures. Invalid input exits with status 2 before anything is written.

#![forbid(unsafe_code)]

// The program's own modules (the library, `cosim`, is everything else): its flags and the
// bodies of its subcommands.
mod args;
mod commands;

use std::process::ExitCode;

use clap::Parser;

use args::{Cli, Command};
use commands::*;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run(a),
        Command::Sweep(a) => sweep_cmd(a),
        Command::Paper(a) => paper_cmd(a),
        Command::Plant(a) => plant_cmd(a),
        Command::Bench(a) => bench_cmd(a),
        Command::Merge(a) => merge_cmd(a),
        Command::TuneFilter(a) => tune_cmd(a),
        Command::Margin(a) => margin_cmd(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// The docs against the real flag definitions (see `cosim::cli::reference`).
#[cfg(test)]
mod docs {
    use clap::{CommandFactory, Parser};
    use cosim::cli::reference;

    fn root() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    #[test]
    fn the_cli_reference_is_current() {
        reference::check_or_write(&crate::args::Cli::command(), &root().join("docs/cli.md")).unwrap();
    }

    #[test]
    fn every_command_line_of_the_docs_parses() {
        let problems =
            reference::check_docs(
                &root(),
                &crate::args::Cli::command(),
                |words| match crate::args::Cli::try_parse_from(words) {
                    Ok(_) => Ok(()),
                    Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelp => Ok(()),
                    Err(e) => Err(e.to_string().lines().next().unwrap_or_default().to_string()),
                },
            );
        assert!(problems.is_empty(), "{}", problems.join("\n"));
    }

    #[test]
    fn the_readme_is_a_front_page_of_at_most_200_lines_of_120_columns() {
        let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
        assert!(readme.lines().count() <= 200, "README.md has {} lines", readme.lines().count());
        for (i, line) in readme.lines().enumerate() {
            assert!(line.chars().count() <= 120, "README.md:{}: {} columns", i + 1, line.chars().count());
        }
    }

    #[test]
    fn every_relative_link_and_image_of_the_docs_resolves() {
        let broken = reference::broken_links(&root());
        assert!(broken.is_empty(), "{}", broken.join("\n"));
    }
}
