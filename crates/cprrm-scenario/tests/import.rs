//! `cprrm import`'s conversion: a robot read from a WireX `.wcrfx` file or
//! a CASPR model (bodies + cables XML) has the same cable lengths, structure
//! matrix and gravity tensions as the same robot written by hand in TOML
//! (fixtures in `tests/fixtures/import/`, written for these tests).

use cprrm::platform::Pose;
use cprrm::statics::{platform_statics, point_statics, PoseStatics};
use cprrm::tension::Method;
use cprrm_scenario::import::{self, ImportedRobot};
use cprrm_scenario::Scenario;
use nalgebra::Vector3;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/import");

fn read(name: &str) -> String {
    std::fs::read_to_string(format!("{DIR}/{name}")).unwrap()
}

fn wirex(name: &str) -> ImportedRobot {
    import::wirex(&read(name), name).unwrap()
}

fn caspr(model: &str) -> ImportedRobot {
    let b = format!("{model}_bodies.xml");
    let c = format!("{model}_cables.xml");
    import::caspr(&read(&b), &b, &read(&c), &c).unwrap()
}

/// The imported TOML, read back the way `cprrm simulate --scenario` does.
fn reload(mut r: ImportedRobot) -> Scenario {
    let text = r.to_toml();
    Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn assert_same(a: &PoseStatics, b: &PoseStatics, what: &str) {
    assert_eq!(a.lengths_m.len(), b.lengths_m.len(), "{what}: cable count");
    for (i, (x, y)) in a.lengths_m.iter().zip(&b.lengths_m).enumerate() {
        assert!(
            (x - y).abs() < 1e-12,
            "{what}: length {}: {x} vs {y}",
            i + 1
        );
    }
    for (i, (r, s)) in a
        .structure_matrix
        .iter()
        .zip(&b.structure_matrix)
        .enumerate()
    {
        for (j, (x, y)) in r.iter().zip(s).enumerate() {
            assert!(
                (x - y).abs() < 1e-12,
                "{what}: AT[{}][{}]: {x} vs {y}",
                i + 1,
                j + 1
            );
        }
    }
    for (x, y) in a.tensions_n.iter().zip(&b.tensions_n) {
        assert!(
            (x - y).abs() < 1e-6 * (1.0 + y.abs()),
            "{what}: tension {x} vs {y}"
        );
    }
}

#[test]
fn rig8_from_wirex_and_caspr_matches_the_hand_written_toml() {
    let hand = Scenario::from_file(format!("{DIR}/rig8.toml"))
        .unwrap()
        .platform_robot()
        .unwrap();
    let poses = [
        ([0.0, 0.0, 0.9], [0.0, 0.0, 0.0]),
        ([0.4, -0.3, 1.2], [0.05, -0.1, 0.2]),
        ([-0.8, 0.5, 0.4], [-0.2, 0.1, 0.0]),
    ];
    for (what, r) in [("wirex", wirex("rig8.wcrfx")), ("caspr", caspr("rig8"))] {
        assert_eq!(r.cables.len(), 8);
        let robot = reload(r).platform_robot().unwrap();
        assert_eq!(robot.platform.mass_kg(), 12.0, "{what}");
        let mut previous: Option<Vec<f64>> = None;
        for (p, o) in poses {
            let pose = Pose::from_angles(Vector3::from(p), o).unwrap();
            let m = Method::parse("closed-form").unwrap();
            let a = platform_statics(&robot, &pose, None, &robot.limits, &m).unwrap();
            let b = platform_statics(&hand, &pose, None, &hand.limits, &m).unwrap();
            assert_same(&a, &b, what);
            // The poses differ: otherwise the comparison is moot.
            if let Some(prev) = &previous {
                assert!((prev[0] - a.lengths_m[0]).abs() > 1e-3);
            }
            previous = Some(a.lengths_m.clone());
        }
        // The centre of mass and the inertia reach the gravity wrench: the
        // weight 12 g through com = (0, 0, 0.01) tilted by 0.3 rad about x.
        let pose = Pose::from_angles(Vector3::new(0.0, 0.0, 0.9), [0.3, 0.0, 0.0]).unwrap();
        let m = Method::parse("closed-form").unwrap();
        let s = platform_statics(&robot, &pose, None, &robot.limits, &m).unwrap();
        let mx = 12.0 * 9.81 * 0.01 * 0.3_f64.sin();
        assert!((s.wrench[2] + 12.0 * 9.81).abs() < 1e-9, "{:?}", s.wrench);
        assert!((s.wrench[3].abs() - mx).abs() < 1e-9, "{:?}", s.wrench);
    }
}

#[test]
fn hang4_point_mass_from_wirex_and_caspr_matches_the_hand_written_toml() {
    let hand = Scenario::from_file(format!("{DIR}/hang4.toml"))
        .unwrap()
        .build()
        .unwrap();
    let m = Method::parse("optimal").unwrap();
    let limits = |sc: &Scenario| {
        let l = sc.tension_limits().unwrap();
        cprrm::tension::TensionLimits::new(
            l.iter().map(|x| x.0).collect::<Vec<_>>().into(),
            l.iter().map(|x| x.1).collect::<Vec<_>>().into(),
        )
        .unwrap()
    };
    let hand_sc = Scenario::from_file(format!("{DIR}/hang4.toml")).unwrap();
    for (what, r) in [("wirex", wirex("hang4.wcrfx")), ("caspr", caspr("hang4"))] {
        let sc = reload(r);
        // cprrm's 3T box has its origin at the upper corner: shifted by
        // (0.4, 0.3, -2.0) m, the anchors are the hand-written ones.
        assert_eq!(sc.cable[2].anchor_m, Some([0.8, 0.6, 0.0]), "{what}");
        assert_eq!(
            [sc.workspace.d_m, sc.workspace.s_m, sc.workspace.v_m],
            [0.8, 0.6, 0.8]
        );
        let model = sc.build().unwrap();
        for p in [[0.4, 0.3, -0.4], [0.2, 0.45, -0.7], [0.7, 0.1, -0.05]] {
            let p = Vector3::from(p);
            let a = point_statics(&model, &p, None, &limits(&sc), &m).unwrap();
            let b = point_statics(&hand, &p, None, &limits(&hand_sc), &m).unwrap();
            assert_same(&a, &b, what);
        }
        // Centre of the box: every cable of length sqrt(0.4^2 + 0.3^2 + 0.4^2).
        let a = point_statics(
            &model,
            &Vector3::new(0.4, 0.3, -0.4),
            None,
            &limits(&sc),
            &m,
        )
        .unwrap();
        let l = (0.16f64 + 0.09 + 0.16).sqrt();
        assert!(a.lengths_m.iter().all(|x| (x - l).abs() < 1e-12));
    }
}

#[test]
fn a_caspr_cables_file_with_its_dtd_reads_the_same() {
    // CASPR's cables files declare the cable set's id in a DTD.
    let c = read("rig8_cables.xml").replace(
        "<cables default_cable_set",
        "<!DOCTYPE cables [\n  <!ATTLIST cable_set id ID #REQUIRED>\n]>\n<cables default_cable_set",
    );
    let b = read("rig8_bodies.xml");
    let with = import::caspr(&b, "b.xml", &c, "c.xml").unwrap();
    assert_eq!(with.cables, caspr("rig8").cables);
}

#[test]
fn the_import_lists_what_it_did_not_map() {
    let w = wirex("rig8.wcrfx");
    let all = w.unmapped.join("\n");
    for v in [
        "base@radius = \"0.040000\" (8 elements)",
        "platform@swing_angle",
        "controller@ipo_clock",
        "cable@elasticity",
        "motor@gear_ratio",
    ] {
        assert!(all.contains(v), "{v} missing:\n{all}");
    }
    for mapped in ["@mass", "@f_max", "@minimum_load", "@r_drum", "/base@x"] {
        assert!(!all.contains(mapped), "{mapped} is mapped:\n{all}");
    }
    let c = caspr("rig8");
    let all = c.unmapped.join("\n");
    for v in ["display_range", "end_location", "cable_set id=\"spare\""] {
        assert!(all.contains(v), "{v} missing:\n{all}");
    }
    let mut c = c;
    let text = c.to_toml();
    assert!(text.starts_with("# cprrm scenario - rig8\n"));
    assert!(
        text.contains("# - links@display_range = \"-2 2 -2 2 0 2\""),
        "{text}"
    );
}

#[test]
fn bad_files_are_refused_with_the_element_and_line() {
    let rig8 = read("rig8.wcrfx");
    // A foreign file.
    let e = import::wirex("<svg>\n</svg>", "x.svg")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "x.svg:1:1: <svg>: is not a WireX robot file: the root element must be <models>, got <svg>"
    );
    // Not XML at all.
    let e = import::wirex("models", "x").unwrap_err().to_string();
    assert!(e.starts_with("x: not well-formed XML"), "{e}");
    // A missing attribute (line 7: chain 1's base).
    let bad = rig8.replacen(" z=\"1.800000\"", "", 1);
    let e = import::wirex(&bad, "f.wcrfx").unwrap_err().to_string();
    assert_eq!(
        e,
        "f.wcrfx:7:9: <base>: has no attribute z (z in m); it is required"
    );
    // A non-numeric value.
    let bad = rig8.replace("mass=\"12.000000\"", "mass=\"twelve\"");
    let e = import::wirex(&bad, "f.wcrfx").unwrap_err().to_string();
    assert!(
        e.contains("<platform>: attribute mass must be a number, got \"twelve\""),
        "{e}"
    );
    // A planar robot.
    let bad = rig8.replace("motionpattern=\"3R3T\"", "motionpattern=\"1R2T\"");
    let e = import::wirex(&bad, "f.wcrfx").unwrap_err().to_string();
    assert!(
        e.starts_with("f.wcrfx:4:3: <robot>: motionpattern = \"1R2T\""),
        "{e}"
    );
    // CASPR: a bad location.
    let b = read("rig8_bodies.xml");
    let c = read("rig8_cables.xml").replacen("-1.5 1.2 1.8", "-1.5 x 1.8", 1);
    let e = import::caspr(&b, "b.xml", &c, "c.xml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(
            "c.xml:11:35: <location>: expects 3 finite numbers (x y z in m), got \"-1.5 x 1.8\""
        ),
        "{e}"
    );
    // CASPR: the files swapped.
    let e = import::caspr(&c, "c.xml", &b, "b.xml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("<cables>: is not a CASPR bodies file"), "{e}");
}
