//! `trainer`: command-line front end. Each subcommand lives in `trainer::cli`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use trainer::cli;

/// Train map-less navigation policies (Reinforced Imitation, Pfeiffer et al. 2018): the 2D
/// simulator, the expert and its demonstrations, and export to policy-core weights files.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Built-in maps, map_server files and procedural map families.
    #[command(subcommand)]
    Maps(trainer::cli::maps::MapsCommand),
    /// Print the simulated laser scan of a robot at a pose: {"scan": [1080 ranges]}, and with
    /// --target a request line of `firmware-sim infer`: {"scan": [...], "target": [x, y]}.
    Scan(cli::sim::ScanArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(cli::sim::BenchCommand),
    /// Write fixed evaluation start/target pairs for a map (JSON lines).
    Pairs(cli::sim::PairsArgs),
    /// Run the expert (move_base-style planner) on random pairs and report how it fares.
    ExpertEval(cli::expert::ExpertEvalArgs),
    /// Record expert demonstrations into a dataset file.
    Demos(cli::expert::DemosArgs),
    /// Behaviour cloning on expert demonstrations (L1 in physical units, Adam, dropout after
    /// the first hidden layer), exported as an f32 weights file.
    Il(cli::il::IlArgs),
    /// Reinforcement learning (CPO or TRPO), from scratch or from an IL policy (--init).
    Rl(cli::rl::RlArgs),
    /// Train a model of the paper's Table II by name (demos, IL, RL, export); --list.
    Zoo(cli::zoo::ZooArgs),
    /// Evaluate a policy (an exported weights file, run through policy-core) on the fixed
    /// evaluation pairs: success / timeout / crash and, against the expert, lambda_d, lambda_t.
    Eval(cli::eval::EvalArgs),
    /// Why a policy fails: every crash and timeout classified from its trajectory (head-on,
    /// side swipe, outside the observed 180 deg, thin obstacle, reversing, oscillating,
    /// wandering), counted per map family, with a picture of one example per class.
    Study(cli::study::StudyArgs),
    /// Write a weights file of a tanh network (by default the paper's 38-1000-300-100-2).
    Export(cli::export::ExportArgs),
    /// Sweeps of zoo runs (recipes x seeds x settings): plan a Slurm array job, run it
    /// locally, follow it, collect a table.
    #[command(subcommand)]
    Sweep(cli::sweep::SweepCommand),
    /// The paper's comparisons: evaluate every `trainer zoo` run of a folder (MODEL-sSEED) on
    /// the test maps and the training rooms; JSON, a Markdown table and training curves.
    Reproduction(cli::reproduction::ReproductionArgs),
    /// Convert the seed's released networks (an RL actor pickle or the frozen IL graph of
    /// ethz-asl/rl-navigation) into a weights file.
    Import(cli::import::ImportArgs),
    /// PNG plots: training curves (success and crash rates, the paper's Fig. 4) and
    /// evaluation bars (success / timeout / crash, Fig. 6).
    #[command(subcommand)]
    Plot(cli::plot::PlotCommand),
}

fn main() -> ExitCode {
    let result = match &Cli::parse().command {
        Command::Maps(command) => trainer::cli::maps::run(command),
        Command::Scan(args) => cli::sim::scan(args),
        Command::Bench(command) => cli::sim::bench(command),
        Command::Pairs(args) => cli::sim::pairs(args),
        Command::ExpertEval(args) => cli::expert::expert_eval(args),
        Command::Demos(args) => cli::expert::demos(args),
        Command::Export(args) => cli::export::run(args),
        Command::Import(args) => cli::import::import(args),
        Command::Reproduction(args) => cli::reproduction::reproduction(args),
        Command::Sweep(command) => cli::sweep::run(command),
        Command::Eval(args) => cli::eval::eval(args),
        Command::Study(args) => cli::study::run(args),
        Command::Il(args) => cli::il::il(args),
        Command::Rl(args) => cli::rl::rl(args),
        Command::Zoo(args) => cli::zoo::zoo(args),
        Command::Plot(command) => cli::plot::run(command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trainer: {e}");
            ExitCode::FAILURE
        }
    }
}
