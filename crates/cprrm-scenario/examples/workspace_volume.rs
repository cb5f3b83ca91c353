//! The wrench-feasible workspace volume of the presets, by method and grid:
//! `cargo run --release -p cprrm-scenario --example workspace_volume`.
//!
//! Gravity only, the scenario's tension limits (paper: 0 to 100 N; camera4:
//! 0.1 to 20 N), the volume counted on n^3 cells with the boundary refined
//! by bisection (see `cprrm::workspace::volume`).

use cprrm::tension::{Method, Objective, TensionLimits};
use cprrm::workspace::{volume, FeasibilitySpec};
use cprrm_scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for (name, methods) in [
        ("paper", vec![Method::Unique]),
        (
            "camera4",
            vec![
                Method::ClosedForm,
                Method::ImprovedClosedForm,
                Method::Optimal(Objective::default()),
            ],
        ),
    ] {
        let (sc, _) = Scenario::preset(name)?;
        let model = sc.build()?;
        let lim = sc.tension_limits()?;
        let limits = TensionLimits::new(
            lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
            lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
        )?;
        for method in methods {
            let feas = FeasibilitySpec::new(method, limits.clone());
            for n in [10, 20, 40] {
                let t0 = std::time::Instant::now();
                let v = volume(&model, &feas, n)?;
                println!(
                    "{name:8} {:22} n = {n:2}: {:.6} m^3 = {:7.3} % of the {:.4} m^3 box ({:.2?})",
                    v.method,
                    v.volume_m3,
                    100.0 * v.fraction,
                    v.box_volume_m3,
                    t0.elapsed()
                );
            }
        }
    }
    Ok(())
}
