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
