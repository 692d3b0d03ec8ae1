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
        Command::Predict(a) => predict_cmd(a),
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
    use cosim::cli::reference;

    fn root() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// Its part of docs/cli.md is current, and every line of it the docs show parses.
    #[test]
    fn the_docs_show_this_program_as_it_is() {
        reference::check_program_docs::<crate::args::Cli>(&root()).unwrap_or_else(|e| panic!("{e}"));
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
