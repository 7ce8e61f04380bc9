//! The command-line switches that turn the controller's layers off, shared by every tool that
//! runs the firmware's controller (`firmware-sim run` and `drive`, `rinav-ros node`): all on
//! by default, as the firmware runs them.

use controller::layers::LayerConfig;

/// `--no-safety-field`, `--no-escape`, `--no-detour`, `--no-rear-limit`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct LayerSwitches {
    /// Run the controller without its laser safety field (on by default, as in the firmware).
    #[arg(long)]
    pub no_safety_field: bool,
    /// Without its deadlock escape (on by default, as in the firmware).
    #[arg(long)]
    pub no_escape: bool,
    /// Without its detour (on by default, as in the firmware).
    #[arg(long)]
    pub no_detour: bool,
    /// Without its rear limit (on by default, as in the firmware).
    #[arg(long)]
    pub no_rear_limit: bool,
}

impl LayerSwitches {
    /// The Kobuki's layers ([`LayerConfig::KOBUKI`]) less those switched off.
    pub fn config(self) -> LayerConfig {
        let kobuki = LayerConfig::KOBUKI;
        LayerConfig {
            safety_field: kobuki.safety_field.filter(|_| !self.no_safety_field),
            escape: kobuki.escape.filter(|_| !self.no_escape),
            detour: kobuki.detour.filter(|_| !self.no_detour),
            rear_limit: kobuki.rear_limit && !self.no_rear_limit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        layers: LayerSwitches,
    }

    #[test]
    fn every_layer_is_on_unless_its_switch_is_given() {
        let on = Cli::try_parse_from(["t"]).unwrap().layers.config();
        assert!(on.safety_field.is_some() && on.escape.is_some() && on.detour.is_some() && on.rear_limit);
        let off = Cli::try_parse_from(["t", "--no-escape", "--no-rear-limit"]).unwrap().layers.config();
        assert!(
            off.safety_field.is_some() && off.escape.is_none() && off.detour.is_some() && !off.rear_limit
        );
        let none = ["t", "--no-safety-field", "--no-escape", "--no-detour", "--no-rear-limit"];
        let none = Cli::try_parse_from(none).unwrap().layers.config();
        assert_eq!((none.safety_field, none.escape, none.detour, none.rear_limit), (None, None, None, false));
    }
}
