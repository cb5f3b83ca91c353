//! `cprrm scenario`: a preset as commented TOML with every key that applies
//! to its robot, or the key reference (`docs/scenario.md`) as Markdown.

use anyhow::Result;
use clap::Args;
use cprrm_scenario::reference;

const LONG_ABOUT: &str = "\
Print a scenario as commented TOML, to start a design from:

    cprrm scenario > mine.toml                    # the paper's CPRRM (3 cables)
    cprrm scenario --preset camera4 > mine.toml   # a 4-cable point-mass robot
    cprrm scenario --preset ipanema1 > mine.toml  # an 8-cable 6-DOF platform

Every key that applies to the preset's robot is printed with its unit,
default and allowed values: the preset's own lines as they are, the keys it
leaves out added with the value they take (or commented out where a key has
no value, such as a per-cable override). The output parses back to the
preset. --reference prints the reference of every key (docs/scenario.md) as
Markdown instead.";

/// Options of `cprrm scenario`.
#[derive(Args, Debug, Clone, Default)]
#[command(long_about = LONG_ABOUT)]
pub struct ScenarioCmdArgs {
    /// The preset to print [default: `paper`]; `--list` lists them.
    #[arg(long, value_name = "NAME", conflicts_with = "reference")]
    pub preset: Option<String>,
    /// Print the key reference (every key: type, unit, default, allowed
    /// values, robots) as Markdown: docs/scenario.md.
    #[arg(long)]
    pub reference: bool,
    /// List the presets, one per line.
    #[arg(long, conflicts_with_all = ["reference", "preset"])]
    pub list: bool,
}

/// The help of every `--preset` option: the presets, from the preset table.
pub fn preset_help() -> String {
    format!(
        "A built-in scenario instead of a file: {} [default: `paper`, the paper's \
         3-cable case study]. `cprrm scenario --preset NAME` prints it with every key",
        reference::preset_names()
    )
}

/// Run `cprrm scenario`.
///
/// # Errors
/// An unknown preset (listing the presets), or stdout closed.
pub fn run(args: &ScenarioCmdArgs) -> Result<()> {
    let text = if args.reference {
        reference::markdown()
    } else if args.list {
        cprrm_scenario::PRESETS
            .iter()
            .map(|(n, _)| format!("{n}\n"))
            .collect()
    } else {
        reference::commented_toml(args.preset.as_deref().unwrap_or("paper"))?
    };
    crate::output::emit(&text)
}
