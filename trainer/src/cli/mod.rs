//! The `trainer` command line: [`Cli`], its subcommands' argument definitions (clap) and what
//! they run.

pub mod args;
pub mod eval;
pub mod expert;
pub mod export;
pub mod il;
pub mod import;
pub mod maps;
pub mod plot;
pub mod reproduction;
pub mod rl;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod zoo;

use clap::{Parser, Subcommand};

/// Train map-less navigation policies (Reinforced Imitation, Pfeiffer et al. 2018): the 2D
/// simulator, the expert and its demonstrations, and export to policy-core weights files.
#[derive(Parser)]
#[command(version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Built-in maps, map_server files and procedural map families.
    #[command(subcommand)]
    Maps(maps::MapsCommand),
    /// Print the simulated laser scan of a robot at a pose: {"scan": [1080 ranges]}, and with
    /// --target a request line of `firmware-sim infer`: {"scan": [...], "target": [x, y]}.
    Scan(sim::ScanArgs),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(sim::BenchCommand),
    /// Write fixed evaluation start/target pairs for a map (JSON lines).
    Pairs(sim::PairsArgs),
    /// Run the expert (move_base-style planner) on random pairs and report how it fares.
    ExpertEval(expert::ExpertEvalArgs),
    /// Record expert demonstrations into a dataset file.
    Demos(expert::DemosArgs),
    /// Behaviour cloning on expert demonstrations (L1 in physical units, Adam, dropout after
    /// the first hidden layer), exported as an f32 weights file.
    Il(il::IlArgs),
    /// Reinforcement learning (CPO or TRPO), from scratch or from an IL policy (--init).
    Rl(rl::RlArgs),
    /// Train a model of the paper's Table II by name (demos, IL, RL, export); --list.
    Zoo(zoo::ZooArgs),
    /// Evaluate a policy (an exported weights file, run through policy-core) on the fixed
    /// evaluation pairs: success / timeout / crash and, against the expert, lambda_d, lambda_t.
    Eval(eval::EvalArgs),
    /// Why a policy fails: every crash and timeout classified from its trajectory (head-on,
    /// side swipe, outside the observed 180 deg, thin obstacle, reversing, oscillating,
    /// wandering), counted per map family, with a picture of one example per class.
    Study(study::StudyArgs),
    /// Write a weights file of a tanh network (by default the paper's 38-1000-300-100-2).
    Export(export::ExportArgs),
    /// Sweeps of zoo runs (recipes x seeds x settings): plan a Slurm array job, run it
    /// locally, follow it, collect a table.
    #[command(subcommand)]
    Sweep(sweep::SweepCommand),
    /// The paper's comparisons: evaluate every `trainer zoo` run of a folder (MODEL-sSEED) on
    /// the test maps and the training rooms; JSON, a Markdown table and training curves.
    Reproduction(reproduction::ReproductionArgs),
    /// Convert the seed's released networks (an RL actor pickle or the frozen IL graph of
    /// ethz-asl/rl-navigation) into a weights file.
    Import(import::ImportArgs),
    /// PNG plots: training curves (success and crash rates, the paper's Fig. 4) and
    /// evaluation bars (success / timeout / crash, Fig. 6).
    #[command(subcommand)]
    Plot(plot::PlotCommand),
}

/// Runs the subcommand of `cli`.
pub fn run(cli: &Cli) -> Result<(), Box<dyn std::error::Error>> {
    match &cli.command {
        Command::Maps(command) => maps::run(command),
        Command::Scan(args) => sim::scan(args),
        Command::Bench(command) => sim::bench(command),
        Command::Pairs(args) => sim::pairs(args),
        Command::ExpertEval(args) => expert::expert_eval(args),
        Command::Demos(args) => expert::demos(args),
        Command::Export(args) => export::run(args),
        Command::Import(args) => import::import(args),
        Command::Reproduction(args) => reproduction::reproduction(args),
        Command::Sweep(command) => sweep::run(command),
        Command::Eval(args) => eval::eval(args),
        Command::Study(args) => study::run(args),
        Command::Il(args) => il::il(args),
        Command::Rl(args) => rl::rl(args),
        Command::Zoo(args) => zoo::zoo(args),
        Command::Plot(command) => plot::run(command),
    }
}
