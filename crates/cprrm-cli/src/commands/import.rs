//! `cprrm import`: a WireX `.wcrfx` robot file or a CASPR model (bodies and
//! cables XML) as a cprrm scenario TOML. The conversion is
//! [`cprrm_scenario::import`]; this module finds the files, writes the
//! TOML and prints what was not mapped.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use cprrm_scenario::import::{self, Format, ImportedRobot};
use cprrm_scenario::{PatternKind, Scenario};

const LONG_ABOUT: &str = "\
Write a cprrm scenario (TOML) from another tool's robot file:

    cprrm import IPAnema.wcrfx --out ipanema.toml            # WireX
    cprrm import IPAnema2_bodies.xml --out ipanema2.toml     # CASPR (finds IPAnema2_cables.xml)
    cprrm import bodies.xml --cables cables.xml > robot.toml  # CASPR, files named

The format comes from the root element: <models> is WireX, <links> a CASPR
bodies file, <cables> a CASPR cables file (the two CASPR files may be given
in either order; a missing one is looked for beside the other,
<model>_bodies.xml with <model>_cables.xml). Single-body robots with a
spatial motion pattern are imported: a point mass (WireX 3T, CASPR T_XYZ)
or a 6-DOF platform (WireX 3R3T, CASPR SPATIAL_EULER_XYZ).

From the file: the anchors, the attachments, the body's mass, centre of mass
and inertia, and the tension limits. Chosen (neither tool models them as
cprrm does): the drums, the drives, the controller and a short reference
line from the box's centre. Both lists, and every value of the file that
was not mapped, are printed on stderr and written as comments at the top of
the TOML. Then: cprrm pose --scenario robot.toml --position X,Y,Z, cprrm
workspace --scenario robot.toml, cprrm simulate --scenario robot.toml.";

/// Options of `cprrm import`.
#[derive(Args, Debug, Clone)]
#[command(long_about = LONG_ABOUT)]
pub struct ImportArgs {
    /// The robot file: WireX `.wcrfx`, or a CASPR `_bodies.xml` or
    /// `_cables.xml`.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// CASPR: the model's other file (its cables file for a bodies FILE, or
    /// the other way round) [default: beside FILE, `<model>_cables.xml` /
    /// `<model>_bodies.xml`].
    #[arg(long, value_name = "FILE")]
    pub cables: Option<PathBuf>,
    /// Write the TOML to this file instead of stdout.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// The scenario's name [default: the robot's name in the file].
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Print nothing on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))
}

/// `<model>_bodies.xml` beside `<model>_cables.xml` and back.
fn sibling(path: &Path, from: &str, to: &str) -> Option<PathBuf> {
    let name = path.file_name()?.to_str()?;
    let stem = name.strip_suffix(from)?;
    Some(path.with_file_name(format!("{stem}{to}")))
}

/// Read the robot of `args`.
///
/// # Errors
/// A file that cannot be read, is not a robot file, or holds a value the
/// importer refuses (one line naming the file, line and element); a CASPR
/// model without its second file.
pub fn robot(args: &ImportArgs) -> Result<ImportedRobot> {
    let name = args.file.display().to_string();
    let text = read(&args.file)?;
    let format = import::detect(&text, &name)?;
    let mut robot = match format {
        Format::WireX => {
            if let Some(c) = &args.cables {
                bail!(
                    "--cables {}: {name} is a WireX robot file, which holds the cables itself; --cables is for CASPR models",
                    c.display()
                );
            }
            import::wirex(&text, &name)?
        }
        Format::CasprBodies | Format::CasprCables => {
            let (from, to, want) = if format == Format::CasprBodies {
                ("_bodies.xml", "_cables.xml", "cables")
            } else {
                ("_cables.xml", "_bodies.xml", "bodies")
            };
            let other = match &args.cables {
                Some(p) => p.clone(),
                None => match sibling(&args.file, from, to) {
                    Some(p) if p.exists() => p,
                    guess => bail!(
                        "{name} is a CASPR {} file: give the model's {want} file with --cables FILE{}",
                        if format == Format::CasprBodies { "bodies" } else { "cables" },
                        guess.map_or(String::new(), |g| format!(" ({} does not exist)", g.display()))
                    ),
                },
            };
            let other_name = other.display().to_string();
            let other_text = read(&other).context("--cables")?;
            let other_format = import::detect(&other_text, &other_name)?;
            match (format, other_format) {
                (Format::CasprBodies, Format::CasprCables) => {
                    import::caspr(&text, &name, &other_text, &other_name)?
                }
                (Format::CasprCables, Format::CasprBodies) => {
                    import::caspr(&other_text, &other_name, &text, &name)?
                }
                _ => bail!(
                    "--cables {other_name}: expected a CASPR {want} file (root <{}>) to go with {name}",
                    if want == "cables" { "cables" } else { "links" }
                ),
            }
        }
    };
    if let Some(n) = &args.name {
        robot.name = n.clone();
    }
    Ok(robot)
}

/// Run `cprrm import`.
///
/// # Errors
/// As [`robot`], or when the output cannot be written.
pub fn run(args: &ImportArgs) -> Result<()> {
    let mut robot = robot(args)?;
    let text = robot.to_toml();
    // The written file must load: check it the way `simulate` reads it.
    let check = Scenario::from_toml_str(&text)
        .map_err(anyhow::Error::from)
        .and_then(|sc| match sc.robot.pattern {
            PatternKind::R3T3 => sc.platform_robot().map(|_| ()).map_err(Into::into),
            PatternKind::T3 => sc.build().map(|_| ()).map_err(Into::into),
        });
    match &args.out {
        Some(path) => crate::output::atomic_write(path, text.as_bytes())?,
        None => crate::output::emit(&text)?,
    }
    if !args.quiet {
        let mut msg = format!(
            "imported {:?} ({}, {} cables) from the {}\n",
            robot.name,
            match robot.pattern {
                PatternKind::R3T3 => "3R3T platform",
                PatternKind::T3 => "3T point mass",
            },
            robot.cables.len(),
            robot.source
        );
        msg.push_str(&format!("chosen ({}):\n", robot.notes.len()));
        for n in &robot.notes {
            msg.push_str(&format!("  - {n}\n"));
        }
        msg.push_str(&format!("not mapped ({}):\n", robot.unmapped.len()));
        for u in &robot.unmapped {
            msg.push_str(&format!("  - {u}\n"));
        }
        if let Some(path) = &args.out {
            msg.push_str(&format!("wrote {}\n", path.display()));
        }
        eprint!("{msg}");
    }
    if let Err(e) = check {
        eprintln!(
            "warning: the imported scenario does not build as it is: {e:#}; edit that key before `cprrm simulate`"
        );
    }
    Ok(())
}
