//! One command-line vocabulary: every long flag of `trainer`, `firmware-sim` and `rinav-ros`
//! is a row of the table in docs/flags.md, with the kind of value it takes, and where the row
//! gives a default, every tool that has the flag defaults to it. A flag that means a count in
//! one subcommand and a file in another cannot pass, nor one the table does not explain.

use clap::CommandFactory;
use std::any::TypeId;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The value kinds of the table, by the type clap parses a flag's value into.
fn kind_of(arg: &clap::Arg) -> Option<&'static str> {
    let parser = arg.get_value_parser();
    let id = parser.type_id();
    let kinds: [(TypeId, &str); 16] = [
        (TypeId::of::<bool>(), "switch"),
        (TypeId::of::<usize>(), "integer"),
        (TypeId::of::<u64>(), "integer"),
        (TypeId::of::<u32>(), "integer"),
        (TypeId::of::<f64>(), "number"),
        (TypeId::of::<f32>(), "number"),
        (TypeId::of::<PathBuf>(), "file"),
        (TypeId::of::<String>(), "text"),
        (TypeId::of::<[f32; 2]>(), "pair"),
        (TypeId::of::<[f64; 2]>(), "pair"),
        (TypeId::of::<[f64; 3]>(), "pose"),
        (TypeId::of::<controller::layers::LayerSelection>(), "layers"),
        (TypeId::of::<firmware_sim::sil::link::Faults>(), "faults"),
        (TypeId::of::<trainer::rl::settings::Setting>(), "setting"),
        // Parsed by name with an error that lists the families.
        (TypeId::of::<navsim::maps::generate::Family>(), "choice"),
        // A sweep's setting: its key and values.
        (TypeId::of::<(String, Vec<String>)>(), "setting"),
    ];
    if !arg.get_possible_values().is_empty() && id != TypeId::of::<bool>() {
        return Some("choice");
    }
    kinds.iter().find(|(t, _)| id == *t).map(|(_, kind)| *kind)
}

/// One use of a flag: the tool and subcommand path, the kind, the default.
struct Use {
    place: String,
    kind: Option<&'static str>,
    default: String,
}

fn collect(command: &clap::Command, place: &str, uses: &mut BTreeMap<String, Vec<Use>>) {
    for arg in command.get_arguments() {
        let Some(long) = arg.get_long() else { continue };
        if ["help", "version"].contains(&long) {
            continue;
        }
        let default =
            arg.get_default_values().iter().map(|v| v.to_string_lossy()).collect::<Vec<_>>().join(",");
        uses.entry(long.to_string()).or_default().push(Use {
            place: place.to_string(),
            kind: kind_of(arg),
            default,
        });
    }
    for sub in command.get_subcommands() {
        collect(sub, &format!("{place} {}", sub.get_name()), uses);
    }
}

/// Every flag of the three tools, by name.
fn every_use() -> BTreeMap<String, Vec<Use>> {
    let mut uses = BTreeMap::new();
    collect(&trainer::cli::Cli::command(), "trainer", &mut uses);
    collect(&firmware_sim::cli::Cli::command(), "firmware-sim", &mut uses);
    collect(&rinav_ros::cli::Cli::command(), "rinav-ros", &mut uses);
    uses
}

/// The rows of docs/flags.md: `| --name | kind | default | meaning |`.
fn table() -> BTreeMap<String, (String, String)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/flags.md");
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter_map(|line| line.strip_prefix("| `--"))
        .map(|row| {
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            let name = cells[0].trim_end_matches('`').to_string();
            let default = cells[2].trim_matches('`').to_string();
            (name, (cells[1].to_string(), default))
        })
        .collect()
}

#[test]
fn every_flag_of_every_tool_means_what_the_one_table_says() {
    let uses = every_use();
    assert!(uses.len() > 80, "the walk found {} flags", uses.len());
    let table = table();
    let mut wrong = Vec::new();
    for (name, places) in &uses {
        let Some((kind, default)) = table.get(name) else {
            let kinds: Vec<_> = places.iter().map(|u| format!("{} ({:?})", u.place, u.kind)).collect();
            wrong.push(format!("--{name} is not in docs/flags.md: {}", kinds.join(", ")));
            continue;
        };
        for u in places {
            if u.kind != Some(kind.as_str()) {
                wrong.push(format!("--{name} in `{}` takes {:?}, the table says {kind}", u.place, u.kind));
            }
            if !default.is_empty() && u.default != *default {
                wrong.push(format!(
                    "--{name} in `{}` defaults to {:?}, the table says {default:?}",
                    u.place, u.default
                ));
            }
        }
    }
    for name in table.keys().filter(|name| !uses.contains_key(*name)) {
        wrong.push(format!("docs/flags.md has --{name}, which no tool has"));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_layers_default_to_the_deployed_configuration_wherever_they_are_chosen() {
    let uses = every_use();
    let places: Vec<(&str, &str)> =
        uses["layers"].iter().map(|u| (u.place.as_str(), u.default.as_str())).collect();
    for tool in ["trainer eval", "trainer study", "firmware-sim run", "firmware-sim drive", "rinav-ros node"]
    {
        assert!(places.contains(&(tool, "all")), "{tool}: {places:?}");
    }
}
