//! `trainer import`.

use crate::export::current_commit;
use crate::import::{Source, actor_weights, il_graph_weights};
use navsim::files::write_atomically;
use std::path::{Path, PathBuf};

/// `trainer import`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["pickle", "il_graph"])))]
pub struct ImportArgs {
    /// A seed RL actor pickle (ethz-asl/rl-navigation
    /// `logs/trained_models_rl_nav/*/weights/weights_actor*.p`).
    #[arg(long)]
    pub pickle: Option<PathBuf>,
    /// The seed's frozen IL graph (`initial_weights/simple_model/model.pb`).
    #[arg(long)]
    pub il_graph: Option<PathBuf>,
    /// The weights file to write.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Model name in the file's provenance (default: the source file's name).
    #[arg(long)]
    pub name: Option<String>,
}

/// The iteration count in a seed file name such as `weights_actor1000.p`, else 0.
fn iterations_in(path: &Path) -> u32 {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let digits: String = stem.chars().rev().take_while(char::is_ascii_digit).collect();
    digits.chars().rev().collect::<String>().parse().unwrap_or(0)
}

/// Imports and writes.
pub fn import(args: &ImportArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (path, kind) = match (&args.pickle, &args.il_graph) {
        (Some(path), _) => (path, "RL actor pickle"),
        (None, Some(path)) => (path, "frozen IL GraphDef"),
        (None, None) => return Err("give --pickle or --il-graph".into()),
    };
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let file_name = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let recipe = format!("import of the ethz-asl/rl-navigation {kind} {file_name}");
    let commit = current_commit();
    let source = Source {
        name: args.name.as_deref().unwrap_or(&file_name),
        recipe: &recipe,
        iterations: iterations_in(path),
        git_commit: &commit,
    };
    let weights =
        if args.pickle.is_some() { actor_weights(&bytes, source) } else { il_graph_weights(&bytes, source) }
            .map_err(|e| format!("{}: {e}", path.display()))?;
    write_atomically(&args.out, &weights).map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!("wrote {} ({}, {} bytes)", args.out.display(), source.name, weights.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::iterations_in;
    use std::path::Path;

    #[test]
    fn the_iteration_count_comes_from_the_seed_file_name() {
        assert_eq!(iterations_in(Path::new("logs/x/weights/weights_actor1000.p")), 1000);
        assert_eq!(iterations_in(Path::new("weights_actor50.p")), 50);
        assert_eq!(iterations_in(Path::new("model.pb")), 0);
    }
}
