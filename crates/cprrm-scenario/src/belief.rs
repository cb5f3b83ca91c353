//! What the controller believes (`[controller.model]`): the scenario the
//! controller's model is built from, and the sensors it reads.

use super::*;
use cprrm::dynamics::Dynamics;

/// Merge `over` into `base`, key by key; tables merge recursively, any
/// other value replaces the base's.
pub(crate) fn merge_table(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_table(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The table at `path` in `root`, created empty where missing.
pub(crate) fn table_at<'a>(
    root: &'a mut toml::Table,
    path: &[&str],
) -> Option<&'a mut toml::Table> {
    let mut t = root;
    for k in path {
        t = t
            .entry((*k).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()?;
    }
    Some(t)
}

impl Scenario {
    /// The scenario as the controller believes it: this one with the
    /// `[controller.model]` overrides applied (and no controller model of
    /// its own). Errors name the `controller.model` key.
    pub fn controller_scenario(&self) -> Result<Scenario, ScenarioError> {
        let m = &self.controller.model;
        let mut root = toml::Table::try_from(self)
            .map_err(|e| invalid("controller.model", format!("cannot be applied: {e}")))?;
        if let Some(toml::Value::Table(c)) = root.get_mut("controller") {
            c.remove("model");
        }
        if m.platform.is_some() && self.platform.is_none() {
            return Err(invalid(
                "controller.model.platform",
                "is given, but the scenario has no [platform] (a 3T robot's body is [carrier])",
            ));
        }
        for (path, over) in [
            (&["carrier"][..], &m.carrier),
            (&["platform"][..], &m.platform),
            (&["motor"][..], &m.motor),
            (&["gear"][..], &m.gear),
            (&["model", "elastic"][..], &m.elastic),
        ] {
            if let Some(over) = over {
                let key = format!("controller.model.{}", path[path.len() - 1]);
                let t =
                    table_at(&mut root, path).ok_or_else(|| invalid(&key, "cannot be applied"))?;
                merge_table(t, over);
            }
        }
        if !m.cable.is_empty() {
            if m.cable.len() != self.cable.len() {
                return Err(invalid(
                    "controller.model.cable",
                    format!(
                        "has {} tables, but the scenario has {} [[cable]] tables: give one per cable (an empty table keeps a cable's values)",
                        m.cable.len(),
                        self.cable.len()
                    ),
                ));
            }
            if let Some(toml::Value::Array(items)) = root.get_mut("cable") {
                for (item, over) in items.iter_mut().zip(&m.cable) {
                    if let Some(t) = item.as_table_mut() {
                        merge_table(t, over);
                    }
                }
            }
        }
        if !m.winch.is_empty() {
            if m.winch.len() != self.winch.len() {
                return Err(invalid(
                    "controller.model.winch",
                    format!(
                        "has {} tables, but the scenario has {} [[winch]] tables: give one per winch table",
                        m.winch.len(),
                        self.winch.len()
                    ),
                ));
            }
            if let Some(toml::Value::Array(items)) = root.get_mut("winch") {
                for (item, over) in items.iter_mut().zip(&m.winch) {
                    if let Some(t) = item.as_table_mut() {
                        merge_table(t, over);
                    }
                }
            }
        }
        let mut sc: Scenario =
            toml::Value::Table(root)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    invalid(
                        "controller.model",
                        format!("cannot be applied: {}", one_line(e.message())),
                    )
                })?;
        if let Some(scale) = &m.drum_radius_scale {
            let key = "controller.model.drum_radius_scale";
            let n = self.n_cables();
            let v = scale.values();
            if v.len() != 1 && v.len() != n {
                return Err(invalid(
                    key,
                    format!(
                        "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                        v.len()
                    ),
                ));
            }
            for x in &v {
                plausible(key, positive(key, *x)?, 0.1, 10.0)?;
            }
            if sc.winch.len() == 1 && v.len() > 1 {
                sc.winch = vec![sc.winch[0]; n];
            }
            for (i, w) in sc.winch.iter_mut().enumerate() {
                w.r0_m *= if v.len() == 1 { v[0] } else { v[i] };
            }
        }
        Ok(sc)
    }

    /// For a robustness study (`cprrm sweep --plant-only`): hold what the
    /// controller believes of the plant key `key` (as for
    /// [`Scenario::set`]: `carrier.mass_kg`, `winch.r0_m`,
    /// `cable[2].motor.resistance_ohm`, ...) at this scenario's value, by
    /// writing that value into `[controller.model]`, so that setting `key`
    /// afterwards changes the plant only. Returns `false`, changing
    /// nothing, when `key` is not a plant key (`controller.kp`,
    /// `trajectory.*`, ...).
    ///
    /// # Errors
    /// If the key's value is not written in this scenario (an optional key
    /// left at its default: give it with `--set`).
    pub fn hold_controller_model(&mut self, key: &str) -> Result<bool, ScenarioError> {
        let path = KeyPath::parse(key)?;
        let root = toml::Table::try_from(&*self)
            .map_err(|e| invalid(key, format!("cannot be held: {e}")))?;
        fn value_at(t: &toml::Table, rest: &[String]) -> Option<toml::Value> {
            let (last, head) = rest.split_last()?;
            let mut t = t;
            for k in head {
                t = t.get(k)?.as_table()?;
            }
            t.get(last).cloned()
        }
        fn put(t: &mut toml::Table, rest: &[String], v: toml::Value) {
            let Some((last, head)) = rest.split_last() else {
                return;
            };
            let mut t = t;
            for k in head {
                let entry = t
                    .entry(k.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                let Some(next) = entry.as_table_mut() else {
                    return;
                };
                t = next;
            }
            t.insert(last.clone(), v);
        }
        let missing = || {
            invalid(
                key,
                "cannot be held for the controller: the scenario does not give its value (give it with --set)",
            )
        };
        if path.rest.is_empty() {
            return Ok(false);
        }
        let m = &mut self.controller.model;
        match path.head.as_str() {
            "carrier" | "platform" | "motor" | "gear" => {
                let section = root
                    .get(&path.head)
                    .and_then(toml::Value::as_table)
                    .ok_or_else(missing)?;
                let v = value_at(section, &path.rest).ok_or_else(missing)?;
                let slot = match path.head.as_str() {
                    "carrier" => &mut m.carrier,
                    "platform" => &mut m.platform,
                    "motor" => &mut m.motor,
                    _ => &mut m.gear,
                };
                put(slot.get_or_insert_with(toml::Table::new), &path.rest, v);
                Ok(true)
            }
            "model" if path.rest[0] == "elastic" && path.rest.len() > 1 => {
                let rest = &path.rest[1..];
                let section = root
                    .get("model")
                    .and_then(|t| t.get("elastic"))
                    .and_then(toml::Value::as_table)
                    .ok_or_else(missing)?;
                let v = value_at(section, rest).ok_or_else(missing)?;
                put(m.elastic.get_or_insert_with(toml::Table::new), rest, v);
                Ok(true)
            }
            "winch" | "cable" => {
                let items = root
                    .get(&path.head)
                    .and_then(toml::Value::as_array)
                    .ok_or_else(missing)?;
                let tables = if path.head == "winch" {
                    &mut m.winch
                } else {
                    &mut m.cable
                };
                if tables.is_empty() {
                    *tables = vec![toml::Table::new(); items.len()];
                }
                let targets: Vec<usize> = match path.index {
                    None => (0..items.len()).collect(),
                    Some(i) if (1..=items.len()).contains(&i) => vec![i - 1],
                    Some(_) => return Err(missing()),
                };
                for i in targets {
                    let t = items[i].as_table().ok_or_else(missing)?;
                    let v = value_at(t, &path.rest).ok_or_else(missing)?;
                    put(&mut tables[i], &path.rest, v);
                }
                Ok(true)
            }
            _ => Ok(false),
        }
    }

    /// The controller's model (`[controller.model]`): the plant's
    /// `dynamics` when no key is given, else the dynamics of
    /// [`Scenario::controller_scenario`], checked as any scenario is, with
    /// the error naming the `controller.model` key.
    pub fn controller_dynamics(&self, plant: &Dynamics) -> Result<Dynamics, ScenarioError> {
        self.controller_belief(plant, None).map(|(d, _)| d)
    }

    /// The controller's model: its [`Dynamics`] (see
    /// [`Scenario::controller_dynamics`]) and, for a 6-DOF platform, the
    /// rigid body it believes in (`[controller.model.platform]`; the
    /// plant's `platform` when no key is given).
    pub fn controller_belief(
        &self,
        plant: &Dynamics,
        platform: Option<&cprrm::task::RigidBody>,
    ) -> Result<(Dynamics, Option<cprrm::task::RigidBody>), ScenarioError> {
        if self.controller.model.is_empty() {
            return Ok((plant.clone(), platform.cloned()));
        }
        let sc = self.controller_scenario()?;
        sc.build()
            .map(|m| (m.dynamics, m.platform.map(|pb| pb.body)))
            .map_err(|e| match e {
                ScenarioError::Invalid { key, reason } => {
                    let key = if key.starts_with("winch") {
                        format!("controller.model.drum_radius_scale (as {key})")
                    } else {
                        format!(
                            "controller.model.{}",
                            key.strip_prefix("model.").unwrap_or(&key)
                        )
                    };
                    invalid(key, reason)
                }
                other => other,
            })
    }

    /// The controller's sensors (`docs/model.md` section 14), checked: each
    /// noise >= 0 and finite, the offsets one or one per cable; any of them
    /// without `controller.period_s` is refused naming both keys, as is rate
    /// noise with a quantising encoder (whose rates are differences of the
    /// measured angles) and current noise (no built-in controller reads the
    /// current).
    pub fn sensors(&self, n: usize) -> Result<cprrm::noise::Sensors, ScenarioError> {
        let c = &self.controller;
        let angle = non_negative("controller.angle_noise_rad", c.angle_noise_rad)?;
        let rate = non_negative("controller.rate_noise_rad_per_s", c.rate_noise_rad_per_s)?;
        let current = non_negative("controller.current_noise_a", c.current_noise_a)?;
        let offsets = c.encoder_offset_rad.values();
        finite_all("controller.encoder_offset_rad", &offsets)?;
        if offsets.len() != 1 && offsets.len() != n {
            return Err(invalid(
                "controller.encoder_offset_rad",
                format!(
                    "has {} values, but the robot has {n} cables: give one value for all cables or one per cable",
                    offsets.len()
                ),
            ));
        }
        if current > 0.0 {
            return Err(invalid(
                "controller.current_noise_a",
                format!(
                    "= {} A: no built-in controller reads the motor current, so the noise would change nothing; omit it",
                    num(current)
                ),
            ));
        }
        let given = [
            ("controller.angle_noise_rad", angle > 0.0),
            ("controller.rate_noise_rad_per_s", rate > 0.0),
            (
                "controller.encoder_offset_rad",
                offsets.iter().any(|o| *o != 0.0),
            ),
        ];
        if c.period_s.is_none() {
            if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
                return Err(invalid(
                    *key,
                    "needs controller.period_s: sensor noise is drawn once per control instant of sampled-data control (a right-hand side that changed at every evaluation would break the adaptive integrator)",
                ));
            }
        }
        if rate > 0.0 && c.encoder_counts_per_turn > 0 {
            return Err(invalid(
                "controller.rate_noise_rad_per_s",
                format!(
                    "cannot be combined with controller.encoder_counts_per_turn = {}: the rates are then backward differences of the measured angles, not a rate sensor's (use controller.angle_noise_rad)",
                    c.encoder_counts_per_turn
                ),
            ));
        }
        Ok(cprrm::noise::Sensors {
            encoder_offset_rad: if offsets.iter().all(|o| *o == 0.0) {
                Vec::new()
            } else {
                (0..n)
                    .map(|i| {
                        if offsets.len() == 1 {
                            offsets[0]
                        } else {
                            offsets[i]
                        }
                    })
                    .collect()
            },
            angle_noise_rad: angle,
            rate_noise_rad_per_s: rate,
            seed: self.simulation.seed,
        })
    }
}
