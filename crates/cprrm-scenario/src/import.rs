//! Robot files of other tools as scenarios (`cprrm import`): WireX's
//! `.wcrfx` robot XML (Pott) and CASPR's model XML (Lau), the bodies file
//! `<model>_bodies.xml` with its cables file `<model>_cables.xml`.
//!
//! The parsers read what both tools say about a single-body cable robot:
//! the frame anchors, the attachments on the body, the body's mass,
//! centre of mass and inertia, the motion pattern (`3T` or `3R3T`) and the
//! cable force limits. Everything else in the file is listed in
//! [`ImportedRobot::unmapped`], with its element path and value, and
//! becomes a comment at the top of the written TOML. The values cprrm needs
//! and neither tool has (drums, drives, a reference path) are chosen by
//! [`ImportedRobot::scenario`] and listed in [`ImportedRobot::notes`].
//!
//! Bad input is refused with one line naming the file, the line and
//! column, and the element: `robot.xml:5:9: <location>: expects 3 numbers
//! (x y z in m), got "1.0 x 2"`.
//!
//! ```
//! use cprrm_scenario::import;
//!
//! let xml = r#"<models version="0.31"><robot name="r" motionpattern="3R3T"><geometry>
//!   <chain id="1"><base x="-2" y="1.5" z="2"/><platform x="-0.1" y="0.1" z="0"/></chain>
//! </geometry><platform mass="10"/></robot></models>"#;
//! let err = import::wirex(xml, "r.wcrfx").unwrap_err().to_string();
//! assert!(err.starts_with("r.wcrfx:1:"), "{err}");
//! assert!(err.contains("<geometry>: has 1 chain"), "{err}");
//! ```

use super::{CableSection, PatternKind, PlatformSection, Scenario, WinchKind};
use roxmltree::{Document, Node};
use std::collections::{BTreeMap, HashSet};

/// Gravity of the imported robots \[m/s^2\]: both CASPR and WireX use
/// 9.81 along -z.
pub const IMPORT_GRAVITY_M_PER_S2: f64 = 9.81;

/// Drum radius \[m\] chosen when the file gives none (CASPR never does).
pub const DEFAULT_DRUM_RADIUS_M: f64 = 0.05;

/// Errors of the importers: one line naming the file, the position and the
/// element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// The text is not well-formed XML.
    #[error("{source_name}: not well-formed XML: {message}")]
    Xml {
        /// The file.
        source_name: String,
        /// roxmltree's message, with the line and column.
        message: String,
    },
    /// An element is missing, foreign or holds a value that cannot be
    /// used.
    #[error("{source_name}:{line}:{column}: <{element}>: {reason}")]
    Invalid {
        /// The file.
        source_name: String,
        /// Line of the element (1-based).
        line: u32,
        /// Column of the element (1-based).
        column: u32,
        /// The element's tag.
        element: String,
        /// What is wrong, with the value.
        reason: String,
    },
}

/// Which tool's file a text is, from its root element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// WireX robot file: root `<models>`.
    WireX,
    /// CASPR bodies file: root `<links>`.
    CasprBodies,
    /// CASPR cables file: root `<cables>`.
    CasprCables,
}

/// The format of `text` from its root element.
///
/// # Errors
/// Not XML, or a root element other than `<models>`, `<links>`, `<cables>`.
pub fn detect(text: &str, source_name: &str) -> Result<Format, ImportError> {
    let doc = parse(text, source_name)?;
    let x = Xml::new(&doc, source_name);
    let root = doc.root_element();
    match root.tag_name().name() {
        "models" => Ok(Format::WireX),
        "links" => Ok(Format::CasprBodies),
        "cables" => Ok(Format::CasprCables),
        other => Err(x.err(
            root,
            format!("is not a robot file: expected the root <models> (WireX .wcrfx), <links> (CASPR bodies) or <cables> (CASPR cables), got <{other}>"),
        )),
    }
}

/// One imported cable: a straight segment from a frame anchor to an
/// attachment on the body.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedCable {
    /// Frame anchor `a_i` \[m\] (world frame).
    pub anchor_m: [f64; 3],
    /// Attachment `b_i` \[m\] (body frame, from the reference point).
    pub attachment_m: [f64; 3],
    /// Smallest tension \[N\].
    pub tension_min_n: f64,
    /// Largest tension \[N\].
    pub tension_max_n: f64,
}

/// A robot read from a WireX or CASPR file, before the values cprrm needs
/// and the file lacks are chosen ([`ImportedRobot::scenario`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedRobot {
    /// The robot's name.
    pub name: String,
    /// Where it came from (tool, file, metadata), for the TOML's header.
    pub source: String,
    /// `3T` (point mass) or `3R3T` (rigid body).
    pub pattern: PatternKind,
    /// Body mass \[kg\].
    pub mass_kg: f64,
    /// Inertia about the centre of mass, body frame \[kg m^2\] (3R3T).
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Centre of mass in the body frame \[m\].
    pub com_m: [f64; 3],
    /// The cables, in file order.
    pub cables: Vec<ImportedCable>,
    /// Drum radius \[m\] when the file gives one (WireX `r_drum`).
    pub drum_radius_m: Option<f64>,
    /// Every value of the file that has no counterpart in the scenario:
    /// `path@attribute = value: why`.
    pub unmapped: Vec<String>,
    /// Assumptions made while reading (a value missing from the file taken
    /// from another); the choices of [`ImportedRobot::scenario`] are added
    /// there.
    pub notes: Vec<String>,
}

// ---------------------------------------------------------------------------
// XML helpers
// ---------------------------------------------------------------------------

fn parse<'a>(text: &'a str, source_name: &str) -> Result<Document<'a>, ImportError> {
    // CASPR's cables files open with a DTD (`<!ATTLIST cable_set id ID>`).
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..roxmltree::ParsingOptions::default()
    };
    Document::parse_with_options(text, options).map_err(|e| ImportError::Xml {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })
}

/// Reading helpers that remember which attributes and texts were used.
struct Xml<'a, 'input> {
    doc: &'a Document<'input>,
    source: &'a str,
    used: std::cell::RefCell<HashSet<(usize, String)>>,
}

impl<'a, 'input> Xml<'a, 'input> {
    fn new(doc: &'a Document<'input>, source: &'a str) -> Self {
        Self {
            doc,
            source,
            used: Default::default(),
        }
    }

    fn err(&self, node: Node, reason: impl Into<String>) -> ImportError {
        let pos = self.doc.text_pos_at(node.range().start);
        ImportError::Invalid {
            source_name: self.source.to_string(),
            line: pos.row,
            column: pos.col,
            element: node.tag_name().name().to_string(),
            reason: reason.into(),
        }
    }

    fn mark(&self, node: Node, what: &str) {
        self.used
            .borrow_mut()
            .insert((node.range().start, what.to_string()));
    }

    fn is_used(&self, node: Node, what: &str) -> bool {
        self.used
            .borrow()
            .contains(&(node.range().start, what.to_string()))
    }

    fn children<'b>(&self, node: Node<'b, 'input>, tag: &str) -> Vec<Node<'b, 'input>> {
        node.children()
            .filter(|c| c.is_element() && c.tag_name().name() == tag)
            .collect()
    }

    fn child_opt<'b>(&self, node: Node<'b, 'input>, tag: &str) -> Option<Node<'b, 'input>> {
        self.children(node, tag).into_iter().next()
    }

    fn child<'b>(
        &self,
        node: Node<'b, 'input>,
        tag: &str,
        what: &str,
    ) -> Result<Node<'b, 'input>, ImportError> {
        self.child_opt(node, tag)
            .ok_or_else(|| self.err(node, format!("has no <{tag}> ({what})")))
    }

    fn number(&self, node: Node, what: &str, text: &str) -> Result<f64, ImportError> {
        let v: f64 = text.trim().parse().map_err(|_| {
            self.err(
                node,
                format!("{what} must be a number, got {:?}", text.trim()),
            )
        })?;
        if !v.is_finite() {
            return Err(self.err(node, format!("{what} must be finite, got {v}")));
        }
        Ok(v)
    }

    fn attr_opt(&self, node: Node, name: &str) -> Result<Option<f64>, ImportError> {
        match node.attribute(name) {
            None => Ok(None),
            Some(text) => {
                self.mark(node, name);
                self.number(node, &format!("attribute {name}"), text)
                    .map(Some)
            }
        }
    }

    fn attr(&self, node: Node, name: &str, what: &str) -> Result<f64, ImportError> {
        self.attr_opt(node, name)?.ok_or_else(|| {
            self.err(
                node,
                format!("has no attribute {name} ({what}); it is required"),
            )
        })
    }

    fn attr_str<'b>(&self, node: Node<'b, 'input>, name: &str) -> Option<&'b str> {
        let v = node.attribute(name);
        if v.is_some() {
            self.mark(node, name);
        }
        v
    }

    /// The numbers of an element's text (CASPR: `<location>0 1 2</location>`).
    fn text_numbers(&self, node: Node, n: usize, what: &str) -> Result<Vec<f64>, ImportError> {
        self.mark(node, "");
        let text = node.text().unwrap_or("").trim();
        let parts: Vec<&str> = text
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|p| !p.is_empty())
            .collect();
        let values: Option<Vec<f64>> = parts
            .iter()
            .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match values {
            Some(v) if v.len() == n => Ok(v),
            _ => Err(self.err(
                node,
                format!(
                    "expects {n} finite number{} ({what}), got {text:?}",
                    if n == 1 { "" } else { "s" }
                ),
            )),
        }
    }

    fn text_number(&self, node: Node, what: &str) -> Result<f64, ImportError> {
        Ok(self.text_numbers(node, 1, what)?[0])
    }

    fn text_vec3(&self, node: Node, what: &str) -> Result<[f64; 3], ImportError> {
        let v = self.text_numbers(node, 3, what)?;
        Ok([v[0], v[1], v[2]])
    }

    /// Every attribute and text that no parser used, grouped by element
    /// path and attribute: `robot/platform@swing_angle = 50`.
    fn unmapped(&self, reasons: &dyn Fn(&str) -> &'static str) -> Vec<String> {
        let mut groups: BTreeMap<(usize, String), Vec<String>> = BTreeMap::new();
        let mut order: BTreeMap<String, usize> = BTreeMap::new();
        for node in self.doc.descendants().filter(|n| n.is_element()) {
            let path = element_path(node);
            for a in node.attributes() {
                if !self.is_used(node, a.name()) {
                    let key = format!("{path}@{}", a.name());
                    let next = order.len();
                    let i = *order.entry(key.clone()).or_insert(next);
                    groups
                        .entry((i, key))
                        .or_default()
                        .push(a.value().trim().to_string());
                }
            }
            let leaf = !node.children().any(|c| c.is_element());
            let text = node.text().unwrap_or("").trim();
            if leaf && !text.is_empty() && !self.is_used(node, "") {
                let next = order.len();
                let i = *order.entry(path.clone()).or_insert(next);
                groups.entry((i, path)).or_default().push(text.to_string());
            }
        }
        groups
            .into_iter()
            .map(|((_, key), values)| {
                let n = values.len();
                let mut distinct: Vec<&String> = Vec::new();
                for v in &values {
                    if !distinct.contains(&v) {
                        distinct.push(v);
                    }
                }
                let shown: Vec<String> =
                    distinct.iter().take(4).map(|v| format!("{v:?}")).collect();
                let more = if distinct.len() > 4 { ", ..." } else { "" };
                let times = if n > 1 {
                    format!(" ({n} elements)")
                } else {
                    String::new()
                };
                let why = reasons(&key);
                format!("{key} = {}{more}{times}: {why}", shown.join(", "))
            })
            .collect()
    }
}

fn element_path(node: Node) -> String {
    let mut names: Vec<&str> = node
        .ancestors()
        .filter(|n| n.is_element())
        .map(|n| n.tag_name().name())
        .collect();
    names.reverse();
    names.join("/")
}

fn identity(m: &[f64; 9]) -> bool {
    let id = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    m.iter().zip(id).all(|(a, b)| (a - b).abs() < 1e-12)
}

fn fmt(v: f64) -> String {
    super::format_number(v)
}

fn fmt3(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", fmt(v[0]), fmt(v[1]), fmt(v[2]))
}

// ---------------------------------------------------------------------------
// WireX
// ---------------------------------------------------------------------------

fn wirex_reason(key: &str) -> &'static str {
    let attr = key.rsplit('@').next().unwrap_or("");
    if key.ends_with("/base@radius") {
        "pulley radius: cprrm's anchors are points (no pulley kinematics)"
    } else if key.starts_with("models/cable@") {
        match attr {
            "elasticity" | "radius" => "set model.elastic.ea_n = E A of the rope by hand (the effective area of a fibre rope is not its nominal one)",
            _ => "cable property with no counterpart in cprrm",
        }
    } else if key.starts_with("models/winch/motor@") {
        "WireX's motor data are not a DC motor model: the drive is chosen instead ([motor], [gear])"
    } else if key.starts_with("models/winch") {
        "winch property with no counterpart in cprrm"
    } else if key.ends_with("@winchtype") || key.ends_with("chain@id") {
        "identifier, not needed: cable i is chain i in file order"
    } else {
        "no counterpart in cprrm"
    }
}

/// Read a WireX `.wcrfx` robot file (root `<models>`, one `<robot>` with a
/// `<geometry>` of `<chain>` elements, each a `<base>` anchor and a
/// `<platform>` attachment; `<platform mass>` with `<inertiatensor>` and
/// `<centerofgravity>`; the force limits from `<winch><cable f_max>` and
/// `<cable minimum_load>`).
///
/// # Errors
/// Not XML, a foreign root, a missing required element or attribute, a
/// value that is not a finite number, or a motion pattern other than `3T`
/// and `3R3T`; one line naming the element.
pub fn wirex(text: &str, source_name: &str) -> Result<ImportedRobot, ImportError> {
    let doc = parse(text, source_name)?;
    let x = Xml::new(&doc, source_name);
    let models = doc.root_element();
    if models.tag_name().name() != "models" {
        return Err(x.err(
            models,
            format!(
                "is not a WireX robot file: the root element must be <models>, got <{}>",
                models.tag_name().name()
            ),
        ));
    }
    let version = x.attr_str(models, "version").unwrap_or("?").to_string();
    let robots = x.children(models, "robot");
    let robot = *robots
        .first()
        .ok_or_else(|| x.err(models, "has no <robot>"))?;
    let mut unmapped = Vec::new();
    if robots.len() > 1 {
        unmapped.push(format!(
            "models/robot: {} robots in the file; only the first one, {:?}, is imported",
            robots.len(),
            robot.attribute("name").unwrap_or("")
        ));
        for r in &robots[1..] {
            for n in r.descendants() {
                for a in n.attributes() {
                    x.mark(n, a.name());
                }
                x.mark(n, "");
            }
        }
    }
    let name = x.attr_str(robot, "name").unwrap_or("imported").to_string();
    let mut meta = Vec::new();
    for key in ["author", "id", "description", "generator"] {
        if let Some(v) = x.attr_str(robot, key) {
            if !v.trim().is_empty() {
                meta.push(format!("{key} {:?}", v.trim()));
            }
        }
    }
    let mp = x.attr_str(robot, "motionpattern").ok_or_else(|| {
        x.err(
            robot,
            "has no attribute motionpattern (\"3T\" or \"3R3T\"); it is required",
        )
    })?;
    let pattern = match mp.trim() {
        "3T" => PatternKind::T3,
        "3R3T" => PatternKind::R3T3,
        other => {
            return Err(x.err(
                robot,
                format!("motionpattern = {other:?}: cprrm simulates spatial robots only, \"3T\" (a point mass) or \"3R3T\" (a 6-DOF platform)"),
            ))
        }
    };
    let k = if pattern == PatternKind::R3T3 { 6 } else { 3 };

    // Force limits: the winch's f_max, the cable's minimum_load.
    let mut f_max = None;
    let mut drum_radius_m = None;
    if let Some(winch) = x.child_opt(models, "winch") {
        if let Some(c) = x.child_opt(winch, "cable") {
            f_max = x.attr_opt(c, "f_max")?.filter(|&v| v > 0.0);
        }
        if let Some(d) = x.child_opt(winch, "drum") {
            drum_radius_m = x.attr_opt(d, "r_drum")?;
            if let Some(r) = drum_radius_m {
                if !(r > 0.0) {
                    return Err(x.err(d, format!("r_drum must be > 0 m, got {r}")));
                }
            }
        }
    }
    let mut notes = Vec::new();
    let f_max = match f_max {
        Some(v) => v,
        None => {
            notes.push("no <winch><cable f_max> > 0 in the file: the largest tension is tension.max_n = 1000 N".to_string());
            1000.0
        }
    };
    let f_min = match x.child_opt(models, "cable") {
        Some(c) => x.attr_opt(c, "minimum_load")?.unwrap_or(0.0),
        None => 0.0,
    };
    if f_min < 0.0 || f_min > f_max {
        return Err(x.err(
            robot,
            format!("cable minimum_load = {f_min} N must be in 0 .. f_max = {f_max} N"),
        ));
    }

    // Geometry.
    let geometry = x.child(robot, "geometry", "the cable anchors")?;
    let chains = x.children(geometry, "chain");
    if chains.len() < k {
        return Err(x.err(
            geometry,
            format!(
                "has {} chain{}, fewer than the {k} degrees of freedom of a {mp} robot",
                chains.len(),
                if chains.len() == 1 { "" } else { "s" }
            ),
        ));
    }
    let mut cables = Vec::with_capacity(chains.len());
    let mut orient: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, chain) in chains.iter().enumerate() {
        let mut point = |tag: &'static str, what: &str| -> Result<[f64; 3], ImportError> {
            let node = x.child(*chain, tag, what)?;
            let p = [
                x.attr(node, "x", "x in m")?,
                x.attr(node, "y", "y in m")?,
                x.attr(node, "z", "z in m")?,
            ];
            let mut m = [0.0; 9];
            let mut all = true;
            for (j, name) in [
                "a11", "a12", "a13", "a21", "a22", "a23", "a31", "a32", "a33",
            ]
            .iter()
            .enumerate()
            {
                match x.attr_opt(node, name)? {
                    Some(v) => m[j] = v,
                    None => all = false,
                }
            }
            if all && !identity(&m) {
                orient.entry(tag).or_default().push(i + 1);
            }
            Ok(p)
        };
        let anchor_m = point("base", "the frame anchor")?;
        let attachment_m = point("platform", "the platform attachment")?;
        cables.push(ImportedCable {
            anchor_m,
            attachment_m,
            tension_min_n: f_min,
            tension_max_n: f_max,
        });
    }
    for (tag, list) in orient {
        let l: Vec<String> = list.iter().map(|i| i.to_string()).collect();
        unmapped.push(format!(
            "models/robot/geometry/chain/{tag}@a11..a33: orientation not the identity in chains {}: cprrm's anchors and attachments are points, their frames are not used",
            l.join(", ")
        ));
    }

    // The body.
    let body = x.child(robot, "platform", "the platform's mass")?;
    let mass_kg = x.attr(body, "mass", "the mass in kg")?;
    if !(mass_kg > 0.0) {
        return Err(x.err(body, format!("mass must be > 0 kg, got {mass_kg}")));
    }
    let mut com_m = [0.0; 3];
    if let Some(c) = x.child_opt(body, "centerofgravity") {
        for (j, a) in ["x", "y", "z"].iter().enumerate() {
            com_m[j] = x.attr_opt(c, a)?.unwrap_or(0.0);
        }
    }
    let mut inertia_kg_m2 = [[0.0; 3]; 3];
    if pattern == PatternKind::R3T3 {
        let t = x.child(body, "inertiatensor", "the inertia tensor in kg m^2")?;
        let axes = ["x", "y", "z"];
        let mut diag = [None; 3];
        for (r, a) in axes.iter().enumerate() {
            diag[r] = x.attr_opt(t, &format!("I{a}{a}"))?;
        }
        let given: Vec<f64> = diag.iter().flatten().copied().collect();
        if given.is_empty() {
            return Err(x.err(t, "has none of Ixx, Iyy, Izz (kg m^2)"));
        }
        let fill = given[0];
        let missing: Vec<String> = axes
            .iter()
            .zip(diag)
            .filter(|(_, d)| d.is_none())
            .map(|(a, _)| format!("I{a}{a}"))
            .collect();
        if !missing.is_empty() {
            notes.push(format!(
                "platform inertiatensor: {} not given, taken equal to the first given diagonal value, {} kg m^2",
                missing.join(", "),
                fmt(fill)
            ));
        }
        for r in 0..3 {
            inertia_kg_m2[r][r] = diag[r].unwrap_or(fill);
            for c in 0..3 {
                if r != c {
                    // WireX writes all nine; either triangle may be given.
                    let v = x.attr_opt(t, &format!("I{}{}", axes[r], axes[c]))?;
                    let w = x.attr_opt(t, &format!("I{}{}", axes[c], axes[r]))?;
                    inertia_kg_m2[r][c] = v.or(w).unwrap_or(0.0);
                }
            }
        }
    } else if let Some(t) = x.child_opt(body, "inertiatensor") {
        unmapped.push(
            "models/robot/platform/inertiatensor: a 3T point mass has no rotational inertia"
                .to_string(),
        );
        for a in t.attributes() {
            x.mark(t, a.name());
        }
    }
    if pattern == PatternKind::T3 && com_m != [0.0; 3] {
        unmapped.push(format!(
            "models/robot/platform/centerofgravity = {}: a 3T point mass has no centre of mass offset",
            fmt3(&com_m)
        ));
        com_m = [0.0; 3];
    }

    let mut source = format!("WireX robot file {source_name} (format {version}), robot {name:?}");
    if !meta.is_empty() {
        source.push_str(&format!(" ({})", meta.join(", ")));
    }
    unmapped.extend(x.unmapped(&wirex_reason));
    Ok(ImportedRobot {
        name,
        source,
        pattern,
        mass_kg,
        inertia_kg_m2,
        com_m,
        cables,
        drum_radius_m,
        unmapped,
        notes,
    })
}

// ---------------------------------------------------------------------------
// CASPR
// ---------------------------------------------------------------------------

fn caspr_reason(key: &str) -> &'static str {
    if key.ends_with("@display_range") {
        "plot range of CASPR's figures"
    } else if key.ends_with("end_location") {
        "end-effector point of CASPR's operational space, not part of the cable model"
    } else if key.contains("/joint@") {
        "joint option (initial pose, bounds) with no counterpart in cprrm"
    } else if key.ends_with("cable_set@id") || key.ends_with("@default_cable_set") {
        "cable set name"
    } else if key.contains("/properties/") {
        "cable property with no counterpart in cprrm (cprrm's cables are rigid or EA-elastic: [model.elastic])"
    } else {
        "no counterpart in cprrm"
    }
}

/// Read a CASPR model: its bodies file (root `<links>`, one
/// `<link_rigid>` with a `<joint type>`, `<physical>` mass, centre of mass
/// and inertia) and its cables file (root `<cables>`, the default
/// `<cable_set>` of `<cable_ideal>` elements, each with `force_min`,
/// `force_max` and two `<attachment>`s: link 0, the frame, and link 1, the
/// body, located from the joint or from the centre of mass as
/// `attachment_reference` says).
///
/// # Errors
/// As [`wirex`]: one line naming the file, line and element.
pub fn caspr(
    bodies: &str,
    bodies_name: &str,
    cables: &str,
    cables_name: &str,
) -> Result<ImportedRobot, ImportError> {
    let bdoc = parse(bodies, bodies_name)?;
    let cdoc = parse(cables, cables_name)?;
    let bx = Xml::new(&bdoc, bodies_name);
    let cx = Xml::new(&cdoc, cables_name);
    let links = bdoc.root_element();
    if links.tag_name().name() != "links" {
        return Err(bx.err(
            links,
            format!(
                "is not a CASPR bodies file: the root element must be <links>, got <{}>",
                links.tag_name().name()
            ),
        ));
    }
    let root = cdoc.root_element();
    if root.tag_name().name() != "cables" {
        return Err(cx.err(
            root,
            format!(
                "is not a CASPR cables file: the root element must be <cables>, got <{}>",
                root.tag_name().name()
            ),
        ));
    }

    // The body.
    let bodies_list: Vec<Node> = links
        .children()
        .filter(|c| c.is_element() && c.tag_name().name().starts_with("link"))
        .collect();
    let link = match bodies_list.as_slice() {
        [one] => *one,
        [] => return Err(bx.err(links, "has no <link_rigid>")),
        many => {
            return Err(bx.err(
                links,
                format!("has {} links: cprrm imports single-body robots (CASPR's SCDM models), not multi-link ones", many.len()),
            ))
        }
    };
    if link.tag_name().name() != "link_rigid" {
        return Err(bx.err(
            link,
            "is not a <link_rigid>: only rigid bodies are imported",
        ));
    }
    let num = bx.attr_opt(link, "num")?;
    if num.is_some_and(|n| n != 1.0) {
        return Err(bx.err(link, "num must be 1 for a single body"));
    }
    let name = bx
        .attr_str(link, "name")
        .unwrap_or("imported")
        .trim()
        .to_string();
    let joint_type = match bx.child_opt(link, "joint") {
        Some(j) => bx
            .attr_str(j, "type")
            .ok_or_else(|| bx.err(j, "has no attribute type (the joint type); it is required"))?
            .trim()
            .to_string(),
        None => {
            let j = bx.child(link, "joint_type", "the joint type")?;
            bx.mark(j, "");
            j.text().unwrap_or("").trim().to_string()
        }
    };
    let pattern = match joint_type.as_str() {
        "SPATIAL_EULER_XYZ" | "SPATIAL_QUATERNION" | "SPATIAL" => PatternKind::R3T3,
        "T_XYZ" | "TRANSLATIONAL_XYZ" => PatternKind::T3,
        other => {
            return Err(bx.err(
                link,
                format!("joint type {other:?}: cprrm simulates spatial robots only, a point mass (T_XYZ) or a 6-DOF body (SPATIAL_EULER_XYZ, SPATIAL_QUATERNION)"),
            ))
        }
    };
    let k = if pattern == PatternKind::R3T3 { 6 } else { 3 };
    let physical = bx.child(link, "physical", "mass and inertia")?;
    let mass_node = bx.child(physical, "mass", "the mass in kg")?;
    let mass_kg = bx.text_number(mass_node, "the mass in kg")?;
    if !(mass_kg > 0.0) {
        return Err(bx.err(mass_node, format!("mass must be > 0 kg, got {mass_kg}")));
    }
    let com_m = match bx.child_opt(physical, "com_location") {
        Some(n) => bx.text_vec3(n, "x y z in m")?,
        None => [0.0; 3],
    };
    let mut notes = Vec::new();
    let mut unmapped = Vec::new();
    let mut inertia_kg_m2 = [[0.0; 3]; 3];
    if let Some(inode) = bx.child_opt(physical, "inertia") {
        let reference = bx
            .attr_str(inode, "ref")
            .unwrap_or("com")
            .trim()
            .to_lowercase();
        let get = |tag: &str| -> Result<f64, ImportError> {
            match bx.child_opt(inode, tag) {
                Some(n) => bx.text_number(n, "kg m^2"),
                None => Ok(0.0),
            }
        };
        let (xx, yy, zz) = (get("Ixx")?, get("Iyy")?, get("Izz")?);
        let (xy, xz, yz) = (get("Ixy")?, get("Ixz")?, get("Iyz")?);
        inertia_kg_m2 = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]];
        match reference.as_str() {
            "com" => {}
            "joint" => {
                // Parallel axes: I_com = I_joint - m (|c|^2 E - c c^T).
                let c = com_m;
                let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
                for (r, row) in inertia_kg_m2.iter_mut().enumerate() {
                    for (col, v) in row.iter_mut().enumerate() {
                        let e = if r == col { 1.0 } else { 0.0 };
                        *v -= mass_kg * (c2 * e - c[r] * c[col]);
                    }
                }
                notes.push("inertia given about the joint (ref=\"joint\"): moved to the centre of mass by the parallel-axis theorem".to_string());
            }
            other => {
                return Err(bx.err(
                    inode,
                    format!("ref = {other:?}: expected \"com\" or \"joint\""),
                ))
            }
        }
        if pattern == PatternKind::T3 {
            if inertia_kg_m2 != [[0.0; 3]; 3] {
                unmapped.push(
                    "links/link_rigid/physical/inertia: a T_XYZ point mass has no rotational inertia"
                        .to_string(),
                );
            }
            inertia_kg_m2 = [[0.0; 3]; 3];
        }
    } else if pattern == PatternKind::R3T3 {
        return Err(bx.err(
            physical,
            "has no <inertia> (kg m^2); a 6-DOF body needs one",
        ));
    }
    let mut com_used = com_m;
    if pattern == PatternKind::T3 && com_m != [0.0; 3] {
        unmapped.push(format!(
            "links/link_rigid/physical/com_location = {}: a point mass has no centre of mass offset",
            fmt3(&com_m)
        ));
        com_used = [0.0; 3];
    }
    if let Some(parent) = bx.child_opt(link, "parent") {
        if let Some(n) = bx.child_opt(parent, "num") {
            let v = bx.text_number(n, "the parent link")?;
            if v != 0.0 {
                return Err(bx.err(n, format!("parent num must be 0 (the frame), got {v}")));
            }
        }
        if let Some(l) = bx.child_opt(parent, "location") {
            let p = bx.text_vec3(l, "x y z in m")?;
            if p != [0.0; 3] {
                notes.push(format!(
                    "the joint sits at {} m in the frame (parent location): cprrm's poses are world positions, p = that location + CASPR's q",
                    fmt3(&p)
                ));
            }
        }
    }

    // The cables: the default cable set.
    let sets = cx.children(root, "cable_set");
    let set = if sets.is_empty() {
        root
    } else {
        let wanted = cx.attr_str(root, "default_cable_set").map(str::trim);
        let chosen = match wanted {
            Some(id) => *sets
                .iter()
                .find(|s| s.attribute("id").map(str::trim) == Some(id))
                .ok_or_else(|| {
                    cx.err(
                        root,
                        format!("default_cable_set = {id:?} names no <cable_set id>"),
                    )
                })?,
            None if sets.len() == 1 => sets[0],
            None => {
                return Err(cx.err(
                    root,
                    format!(
                    "has {} <cable_set>s and no default_cable_set attribute saying which to import",
                    sets.len()
                ),
                ))
            }
        };
        cx.mark(chosen, "id");
        for s in &sets {
            if s.range() != chosen.range() {
                unmapped.push(format!(
                    "cables/cable_set id={:?}: another cable set; the default one, {:?}, is imported",
                    s.attribute("id").unwrap_or(""),
                    chosen.attribute("id").unwrap_or("")
                ));
                for n in s.descendants() {
                    for a in n.attributes() {
                        cx.mark(n, a.name());
                    }
                    cx.mark(n, "");
                }
            }
        }
        chosen
    };
    let mut cables = Vec::new();
    for c in set.children().filter(|c| c.is_element()) {
        let tag = c.tag_name().name();
        match tag {
            "cable_ideal" => {}
            "cable_linear_spring" => {
                unmapped.push(format!(
                    "cable {:?} is a linear spring: imported as a rigid cable; its stiffness is not mapped (cprrm's elastic cables have k = EA/L, [model.elastic])",
                    c.attribute("name").unwrap_or("")
                ));
            }
            other => {
                return Err(cx.err(
                    c,
                    format!("cable type <{other}> is not supported: cprrm imports <cable_ideal> (and <cable_linear_spring> as rigid)"),
                ))
            }
        }
        cx.attr_str(c, "name");
        let reference = cx
            .attr_str(c, "attachment_reference")
            .unwrap_or("joint")
            .trim()
            .to_lowercase();
        if reference != "joint" && reference != "com" {
            return Err(cx.err(
                c,
                format!("attachment_reference = {reference:?}: expected \"joint\" or \"com\""),
            ));
        }
        let props = cx.child(c, "properties", "force_min and force_max")?;
        let fmin_node = cx.child(props, "force_min", "the smallest tension in N")?;
        let fmax_node = cx.child(props, "force_max", "the largest tension in N")?;
        let tension_min_n = cx.text_number(fmin_node, "N")?;
        let tension_max_n = cx.text_number(fmax_node, "N")?;
        if tension_min_n < 0.0 || tension_min_n > tension_max_n {
            return Err(cx.err(
                fmin_node,
                format!(
                    "force_min = {tension_min_n} N must be in 0 .. force_max = {tension_max_n} N"
                ),
            ));
        }
        let atts = cx.child(c, "attachments", "the two attachment points")?;
        let list = cx.children(atts, "attachment");
        if list.len() != 2 {
            return Err(cx.err(
                atts,
                format!("has {} <attachment>s: cprrm's cables are one straight segment, frame (link 0) to body (link 1)", list.len()),
            ));
        }
        let mut anchor = None;
        let mut attachment = None;
        for a in list {
            let l = cx.child(a, "link", "0 for the frame, 1 for the body")?;
            let link_num = cx.text_number(l, "the link number")?;
            let loc = cx.text_vec3(cx.child(a, "location", "x y z in m")?, "x y z in m")?;
            if link_num == 0.0 {
                anchor = Some(loc);
            } else if link_num == 1.0 {
                attachment = Some(loc);
            } else {
                return Err(cx.err(
                    l,
                    format!("link must be 0 (frame) or 1 (body), got {link_num}"),
                ));
            }
        }
        let (Some(anchor_m), Some(mut attachment_m)) = (anchor, attachment) else {
            return Err(cx.err(
                atts,
                "needs one attachment on link 0 (the frame) and one on link 1 (the body)",
            ));
        };
        if reference == "com" {
            for j in 0..3 {
                attachment_m[j] += com_m[j];
            }
        }
        cables.push(ImportedCable {
            anchor_m,
            attachment_m,
            tension_min_n,
            tension_max_n,
        });
    }
    if cables.len() < k {
        return Err(cx.err(
            set,
            format!(
                "has {} cable{}, fewer than the {k} degrees of freedom of the body",
                cables.len(),
                if cables.len() == 1 { "" } else { "s" }
            ),
        ));
    }
    unmapped.extend(bx.unmapped(&caspr_reason));
    unmapped.extend(cx.unmapped(&caspr_reason));
    Ok(ImportedRobot {
        name,
        source: format!("CASPR model {bodies_name} + {cables_name} (joint {joint_type})"),
        pattern,
        mass_kg,
        inertia_kg_m2,
        com_m: com_used,
        cables,
        drum_radius_m: None,
        unmapped,
        notes,
    })
}

// ---------------------------------------------------------------------------
// The scenario
// ---------------------------------------------------------------------------

impl ImportedRobot {
    /// The scenario of this robot, with the values the file lacks chosen
    /// (each appended to [`ImportedRobot::notes`]):
    ///
    /// - the box: the anchors' bounding box (3R3T: `workspace.lower_m`,
    ///   `upper_m`); a flat extent (all anchors at one height) is made as
    ///   deep as the box is wide, below the anchors. A 3T robot is shifted
    ///   so that the box's upper corner of least x and y is the origin
    ///   (cprrm's 3T box is `0..d x 0..s x -v..0`), which moves no cable
    ///   length;
    /// - one single-layer drum per cable, of the file's drum radius (else
    ///   [`DEFAULT_DRUM_RADIUS_M`]), with room for twice the box diagonal
    ///   plus 1 m and half of it wound at the start;
    /// - the `ipanema1` preset's drive (48 V DC motor), its gear ratio
    ///   sized so that the largest tension needs at most the motor's rated
    ///   current;
    /// - the PID with the inverse-dynamics feedforward, the run starting in
    ///   static equilibrium;
    /// - a line from the box's centre by a tenth of the box in x and y and
    ///   a twentieth in z, at 0.1 m/s.
    pub fn scenario(&mut self) -> Scenario {
        let (mut sc, _) = Scenario::preset("ipanema1").expect("the ipanema1 preset parses");
        sc.name = self.name.clone();
        sc.robot.pattern = self.pattern;

        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in &self.cables {
            for j in 0..3 {
                lo[j] = lo[j].min(c.anchor_m[j]);
                hi[j] = hi[j].max(c.anchor_m[j]);
            }
        }
        let widest = (0..3).map(|j| hi[j] - lo[j]).fold(0.0, f64::max);
        let flat_depth = if widest > 0.0 { widest } else { 1.0 };
        for (j, axis) in ["x", "y", "z"].iter().enumerate() {
            if hi[j] - lo[j] < 1e-9 {
                if j == 2 {
                    lo[2] = hi[2] - flat_depth;
                } else {
                    lo[j] -= flat_depth / 2.0;
                    hi[j] += flat_depth / 2.0;
                }
                self.notes.push(format!(
                    "all anchors have the same {axis}: the box is given {} m in {axis}{}",
                    fmt(flat_depth),
                    if j == 2 {
                        ", below the anchors"
                    } else {
                        ", centred on them"
                    }
                ));
            }
        }
        let extent: Vec<f64> = (0..3).map(|j| hi[j] - lo[j]).collect();
        let diagonal = extent.iter().map(|e| e * e).sum::<f64>().sqrt();

        // 3T: cprrm's box has its origin at the upper corner.
        let shift = if self.pattern == PatternKind::T3 {
            let s = [-lo[0], -lo[1], -hi[2]];
            if s.iter().any(|v| v.abs() > 0.0) {
                self.notes.push(format!(
                    "the robot is shifted by {} m so that the 3T box 0..d x 0..s x -v..0 holds it (cable lengths and the structure matrix are unchanged at the shifted pose)",
                    fmt3(&s)
                ));
            }
            s
        } else {
            [0.0; 3]
        };
        let shifted = |p: [f64; 3]| [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]];

        // Drums: room for the free length's whole range either way.
        let r0 = self.drum_radius_m.unwrap_or(DEFAULT_DRUM_RADIUS_M);
        let capacity_needed = 2.0 * diagonal + 1.0;
        let turns = (capacity_needed / (2.0 * std::f64::consts::PI * r0))
            .ceil()
            .max(1.0);
        let capacity = turns * 2.0 * std::f64::consts::PI * r0;
        let wound = capacity / 2.0;
        self.notes.push(format!(
            "one single-layer drum per cable: radius {} m{}, {} turns ({} m), {} m wound at the start",
            fmt(r0),
            if self.drum_radius_m.is_some() { " (the file's r_drum)" } else { "" },
            turns,
            fmt(round6(capacity)),
            fmt(round6(wound))
        ));
        let winch = &mut sc.winch[0];
        winch.kind = WinchKind::SingleLayer;
        winch.r0_m = r0;
        winch.guide_point_m = [0.0, 4.0 * r0];
        winch.layers = turns as u32;
        winch.initial_wound_m = None;
        sc.winch.truncate(1);

        // Tension limits: common ones in [tension], the others per cable.
        let first = &self.cables[0];
        let common = self.cables.iter().all(|c| {
            c.tension_min_n == first.tension_min_n && c.tension_max_n == first.tension_max_n
        });
        let t_max = self
            .cables
            .iter()
            .map(|c| c.tension_max_n)
            .fold(0.0, f64::max);
        sc.tension.min_n = first.tension_min_n;
        sc.tension.max_n = first.tension_max_n;
        sc.cable = self
            .cables
            .iter()
            .map(|c| CableSection {
                anchor_m: Some(shifted(c.anchor_m)),
                attachment_m: Some(c.attachment_m),
                initial_wound_m: Some(round6(wound)),
                tension_min_n: (!common).then_some(c.tension_min_n),
                tension_max_n: (!common).then_some(c.tension_max_n),
                ..CableSection::default()
            })
            .collect();

        // The drive: the preset's motor, the gear sized to the force.
        let motor = &sc.motor;
        let torque_motor = motor.torque_constant_nm_per_a * motor.rated_current_a;
        let ratio = (t_max * r0 / torque_motor).ceil().max(1.0);
        sc.gear.ratio = ratio;
        self.notes.push(format!(
            "the drive of every cable: the ipanema1 preset's {} V DC motor ({} N m at its rated {} A) with a {}:1 gear, so that {} N at the drum radius {} m is within the rated current",
            fmt(motor.rated_voltage_v),
            fmt(torque_motor),
            fmt(motor.rated_current_a),
            fmt(ratio),
            fmt(t_max),
            fmt(r0)
        ));

        // The body.
        match self.pattern {
            PatternKind::R3T3 => {
                sc.workspace.lower_m = Some(lo);
                sc.workspace.upper_m = Some(hi);
                sc.platform = Some(PlatformSection {
                    mass_kg: self.mass_kg,
                    inertia_kg_m2: self.inertia_kg_m2,
                    com_m: self.com_m,
                    gravity_m_per_s2: IMPORT_GRAVITY_M_PER_S2,
                    orientation_rad: [0.0; 3],
                    orientation_end_rad: None,
                });
                sc.carrier = Default::default();
            }
            PatternKind::T3 => {
                sc.workspace.lower_m = None;
                sc.workspace.upper_m = None;
                sc.workspace.d_m = extent[0];
                sc.workspace.s_m = extent[1];
                sc.workspace.v_m = extent[2];
                sc.platform = None;
                sc.carrier.mass_kg = self.mass_kg;
                sc.carrier.gravity_m_per_s2 = IMPORT_GRAVITY_M_PER_S2;
            }
        }

        // The reference: a short line from the centre.
        let centre = shifted([
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        ]);
        let end = [
            centre[0] + extent[0] / 10.0,
            centre[1] + extent[1] / 10.0,
            centre[2] + extent[2] / 20.0,
        ];
        let start = centre.map(round6);
        let end = end.map(round6);
        let length = (0..3)
            .map(|j| (end[j] - start[j]).powi(2))
            .sum::<f64>()
            .sqrt();
        sc.trajectory.start_m = start;
        sc.trajectory.end_m = end;
        sc.trajectory.v_max_m_per_s = 0.1;
        sc.trajectory.ramp_s = 1.0;
        sc.simulation.duration_s = (length / 0.1 + 2.0).ceil();
        self.notes.push(format!(
            "the reference: a line from the box's centre {} m to {} m at 0.1 m/s, {} s simulated",
            fmt3(&start),
            fmt3(&end),
            fmt(sc.simulation.duration_s)
        ));
        sc
    }

    /// The scenario as TOML, with the source, the notes and every unmapped
    /// value as comments at the top; [`Scenario::from_toml_str`] reads it.
    pub fn to_toml(&mut self) -> String {
        let sc = self.scenario();
        let mut out = String::new();
        out.push_str(&format!("# cprrm scenario - {}\n#\n", self.name));
        out.push_str(&format!(
            "# Imported by `cprrm import` from the {}.\n",
            self.source
        ));
        out.push_str("# The geometry (anchors, attachments), the body (mass, centre of mass,\n# inertia), the motion pattern and the tension limits come from the file.\n");
        out.push_str("#\n# Chosen, not in the file:\n");
        for n in &self.notes {
            push_wrapped(&mut out, n);
        }
        out.push_str("#\n");
        if self.unmapped.is_empty() {
            out.push_str("# Every value of the file was mapped.\n");
        } else {
            out.push_str(&format!(
                "# Not mapped ({} values of the file with no counterpart here):\n",
                self.unmapped.len()
            ));
            for u in &self.unmapped {
                push_wrapped(&mut out, u);
            }
        }
        out.push('\n');
        // Inline arrays (`[1.0, 2.0, 3.0]`), one key a line, as the presets.
        out.push_str(&toml::to_string(&sc).expect("a scenario always serializes to TOML"));
        out
    }
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// A `# - text` comment line (text kept on one line, newlines removed).
fn push_wrapped(out: &mut String, text: &str) {
    out.push_str("# - ");
    out.push_str(&text.replace(['\n', '\r'], " "));
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    const WIREX: &str = r#"<?xml version="1.0"?>
<models version="0.31">
  <robot name="cube6" motionpattern="3R3T" author="test">
    <geometry>
      <chain id="1"><base x="-1" y="-1" z="1" radius="0.05"/><platform x="-0.1" y="-0.1" z="0"/></chain>
      <chain id="2"><base x="1" y="-1" z="1"/><platform x="0.1" y="-0.1" z="0"/></chain>
      <chain id="3"><base x="1" y="1" z="1"/><platform x="0.1" y="0.1" z="0"/></chain>
      <chain id="4"><base x="-1" y="1" z="1"/><platform x="-0.1" y="0.1" z="0"/></chain>
      <chain id="5"><base x="-1" y="-1" z="-1"/><platform x="-0.1" y="-0.1" z="0"/></chain>
      <chain id="6"><base x="1" y="1" z="-1"/><platform x="0.1" y="0.1" z="0"/></chain>
    </geometry>
    <platform mass="2" swing_angle="50"><inertiatensor Ixx="0.1" Iyy="0.2" Izz="0.3"/></platform>
  </robot>
  <winch name="w"><cable f_max="300" max_velocity="2"/><drum r_drum="0.04"/></winch>
</models>"#;

    #[test]
    fn wirex_reads_the_geometry_and_lists_the_rest() {
        let r = wirex(WIREX, "t.wcrfx").unwrap();
        assert_eq!(r.pattern, PatternKind::R3T3);
        assert_eq!(r.cables.len(), 6);
        assert_eq!(r.cables[5].anchor_m, [1.0, 1.0, -1.0]);
        assert_eq!(r.cables[5].attachment_m, [0.1, 0.1, 0.0]);
        assert_eq!(r.cables[0].tension_max_n, 300.0);
        assert_eq!(r.inertia_kg_m2[2][2], 0.3);
        assert_eq!(r.drum_radius_m, Some(0.04));
        let all = r.unmapped.join("\n");
        for v in [
            "base@radius = \"0.05\"",
            "platform@swing_angle",
            "cable@max_velocity",
        ] {
            assert!(all.contains(v), "{v} missing from\n{all}");
        }
        assert!(!all.contains("@mass"), "{all}");
    }

    #[test]
    fn wirex_refuses_a_non_number_naming_the_line() {
        let bad = WIREX.replace(
            r#"<base x="1" y="1" z="-1"/>"#,
            r#"<base x="1" y="one" z="-1"/>"#,
        );
        let e = wirex(&bad, "t.wcrfx").unwrap_err().to_string();
        assert_eq!(
            e,
            "t.wcrfx:10:21: <base>: attribute y must be a number, got \"one\""
        );
    }

    #[test]
    fn caspr_joint_inertia_moves_to_the_centre_of_mass() {
        let bodies = r#"<links><link_rigid num="1" name="b"><joint type="SPATIAL_EULER_XYZ"/>
          <physical><mass>2</mass><com_location>0 0 0.5</com_location>
          <inertia ref="joint"><Ixx>1</Ixx><Iyy>1</Iyy><Izz>0.5</Izz></inertia></physical>
          </link_rigid></links>"#;
        let mut cables = String::from("<cables>");
        for i in 0..6 {
            let s = if i % 2 == 0 { 1.0 } else { -1.0 };
            cables.push_str(&format!(
                "<cable_ideal name=\"c{i}\" attachment_reference=\"com\"><properties><force_min>1</force_min><force_max>50</force_max></properties><attachments><attachment><link>0</link><location>{s} {i} 2</location></attachment><attachment><link>1</link><location>0 0 0</location></attachment></attachments></cable_ideal>"
            ));
        }
        cables.push_str("</cables>");
        let r = caspr(bodies, "b.xml", &cables, "c.xml").unwrap();
        // I_com = I_joint - m (|c|^2 E - c c^T), c = (0, 0, 0.5), m = 2.
        assert!((r.inertia_kg_m2[0][0] - 0.5).abs() < 1e-12);
        assert!((r.inertia_kg_m2[1][1] - 0.5).abs() < 1e-12);
        assert!((r.inertia_kg_m2[2][2] - 0.5).abs() < 1e-12);
        // attachment_reference = "com": b = com + location.
        assert_eq!(r.cables[0].attachment_m, [0.0, 0.0, 0.5]);
    }

    #[test]
    fn detect_names_a_foreign_root() {
        let e = detect("<svg width=\"1\"/>", "x.svg")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("x.svg:1:1: <svg>: is not a robot file"),
            "{e}"
        );
        assert_eq!(detect("<links/>", "b").unwrap(), Format::CasprBodies);
    }
}
