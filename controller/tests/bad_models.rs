//! Bad input: each malformed URDF or variant gives typed errors naming the
//! file, the element or field and the line, all of them at once, never a
//! panic. The corpus below snapshots every message (`cargo insta review`
//! after a deliberate change); the named tests pin the rules.
//!
//! A case that loads is a failure of the corpus, and every message line must
//! carry `file:line` (overrides come from a scenario, not a file, and say
//! `overrides:` instead).

use std::path::Path;

use rns_controller::variant::VariantFile;
use rns_controller::{Model, ModelErrors, ModelOverrides};

#[path = "corpus/bad_models.rs"]
mod bad_models_corpus;
use bad_models_corpus::*;

fn load(urdf: &str, variant: &str) -> Result<Model, ModelErrors> {
    Model::from_texts(urdf, Path::new("t.urdf"), variant, Path::new("t.toml"), &ModelOverrides::default())
}

fn err(urdf: &str, variant: &str) -> String {
    match load(urdf, variant) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn corpus_every_case_fails_with_located_messages() {
    for (name, urdf, variant, ov) in corpus() {
        let r = Model::from_texts(&urdf, Path::new("t.urdf"), &variant, Path::new("t.toml"), &ov);
        let e = match r {
            Ok(_) => panic!("case `{name}` loaded; a bad-model case that loads is a failure"),
            Err(e) => e,
        };
        let text = e.to_string();
        for line in text.lines() {
            let located = line.starts_with("overrides: ")
                || ["t.urdf:", "t.toml:"].iter().any(|f| {
                    line.strip_prefix(f).is_some_and(|rest| rest.chars().next().is_some_and(|c| c.is_ascii_digit()))
                });
            assert!(located, "case `{name}`: message without file:line: {line}");
        }
        insta::assert_snapshot!(name, text);
    }
}

#[test]
fn truncated_and_garbled_files_never_panic() {
    // Every prefix of a URDF and of a variant (every 5th byte), and every
    // single-byte corruption of the variant's numbers: errors, never a panic.
    let urdf = mimic_hand();
    let variant =
        format!("{MIMIC_VARIANT}[[coupling]]\njoint = \"f2\"\ncable = {{ stiffness = 1.0, damping = 0.1 }}\n");
    let mut loaded = 0;
    for cut in (0..urdf.len()).step_by(5) {
        loaded += usize::from(load(&urdf[..cut], &variant).is_ok());
    }
    for cut in (0..variant.len()).step_by(5) {
        loaded += usize::from(load(&urdf, &variant[..cut]).is_ok());
    }
    for bad in ["nan", "inf", "-inf", "1e400", "-1"] {
        for (i, _) in variant.match_indices("1.0") {
            let v = format!("{}{bad}{}", &variant[..i], &variant[i + 3..]);
            let _ = load(&urdf, &v);
        }
        for (i, _) in urdf.match_indices("0.1") {
            let u = format!("{}{bad}{}", &urdf[..i], &urdf[i + 3..]);
            let _ = load(&u, &variant);
        }
    }
    assert!(load(&urdf, &variant).is_ok(), "the uncut files load");
    assert!(loaded < 3, "hardly any prefix is a valid model ({loaded})");
}

#[test]
fn a_non_finite_base_rest_position_is_located() {
    let e = err(&chain(), &VARIANT.replacen("damping = 1.0", "damping = 1.0\nrest = nan", 1));
    assert!(e.starts_with("t.toml:7:") && e.contains("base[0].rest") && e.contains("not finite"), "{e}");
}

#[test]
fn the_good_chain_loads() {
    let m = load(&chain(), VARIANT).unwrap();
    assert_eq!(m.joint_names(), ["base", "j1", "j2", "j3"]);
    assert_eq!(m.group("arm").unwrap().indices, vec![1, 2]);
    assert!(m.warnings.is_empty() && m.locked.is_empty());
}

#[test]
fn all_bad_inertias_are_reported_in_one_run() {
    let e = load(&corpus().into_iter().find(|c| c.0 == "inertias_all_at_once").unwrap().1, VARIANT).unwrap_err();
    assert_eq!(e.len(), 4, "{e}");
    let text = e.to_string();
    for l in ["link `a`", "link `b`", "link `c`", "link `d`"] {
        assert!(text.contains(l), "{text}");
    }
}

#[test]
fn visuals_textures_and_missing_meshes_never_fail_a_load() {
    let urdf = chain()
        .replace(
            "<link name=\"world\"/>",
            "<material name=\"skin\"><texture/></material>\n  <link name=\"world\"><visual><geometry><mesh filename=\"package://gone/x.stl\"/></geometry><material name=\"m\"><texture/></material></visual></link>",
        )
        .replace("</robot>", "<gazebo reference=\"a\"><material>Gazebo/Red</material></gazebo>\n<transmission name=\"t\"><joint name=\"j1\"/></transmission>\n</robot>");
    assert!(urdf_rs::read_from_string(&urdf).is_err(), "urdf-rs alone fails on these");
    let m = load(&urdf, VARIANT).unwrap();
    assert_eq!(m.nq(), 4);
}

#[test]
fn point_masses_merged_into_a_moving_body_are_accepted() {
    // A 0.1 kg sensor with zero inertia fixed to link d (Pinocchio and MuJoCo accept it).
    let urdf = chain().replace(
        "</robot>",
        &format!(
            "{}  <joint name=\"sensor_joint\" type=\"fixed\"><parent link=\"d\"/><child link=\"sensor\"/><origin xyz=\"0.1 0 0\"/></joint>\n</robot>",
            link_with("sensor", "0.1", ["0", "0", "0"])
        ),
    );
    let m = load(&urdf, VARIANT).unwrap();
    assert!((m.bodies[3].inertia.m - 1.1).abs() < 1e-15);
    assert!(m.warnings.is_empty());
}

#[test]
fn roundoff_inertias_are_repaired_with_a_warning() {
    // An antenna fixed to link d, principal moments (-3.5e-8, 9e-8, 9e-8):
    // 40 % of its own largest, but 3.5e-7 of the body it belongs to (d, 0.1).
    // And d itself: (0.1, 0.1, 0.2000001), a triangle deficit of 5e-7 of its largest.
    let urdf = chain()
        .replace(
            "</robot>",
            &format!(
                "{}  <joint name=\"antenna_joint\" type=\"fixed\"><parent link=\"d\"/><child link=\"antenna\"/></joint>\n</robot>",
                link_with("antenna", "0.01", ["9e-8", "9e-8", "-3.5e-8"])
            ),
        );
    let d = r#"<link name="d">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#;
    let urdf = urdf.replacen(d, &d.replace(r#"izz="0.1""#, r#"izz="0.2000001""#), 1);
    let m = load(&urdf, VARIANT).unwrap();
    assert_eq!(m.warnings.len(), 2, "{:?}", m.warnings);
    assert!(m.warnings.iter().any(|w| w.contains("link `antenna`") && w.contains("negative")), "{:?}", m.warnings);
    assert!(m.warnings.iter().any(|w| w.contains("link `d`") && w.contains("triangle")), "{:?}", m.warnings);
    assert!(m.warnings.iter().all(|w| w.starts_with("t.urdf:")), "{:?}", m.warnings);
}

/// `VARIANT` with a `repair_inertia` list (before the tables).
fn repairing(patterns: &str) -> String {
    VARIANT.replacen("urdf = \"t.urdf\"\n", &format!("urdf = \"t.urdf\"\nrepair_inertia = {patterns}\n"), 1)
}

#[test]
fn a_link_welded_to_the_world_is_in_no_body_so_its_inertia_only_warns() {
    // A plate fixed to the world (nothing moves it) with a triangle deficit
    // of 30 % of its own largest moment, and a massless frame with an inertia.
    let welded = format!(
        "{}{}  <joint name=\"plate_joint\" type=\"fixed\"><parent link=\"world\"/><child link=\"plate\"/></joint>\n  \
         <joint name=\"mark_joint\" type=\"fixed\"><parent link=\"plate\"/><child link=\"mark\"/></joint>\n</robot>",
        link_with("plate", "1", ["0.1", "0.1", "0.5"]),
        link_with("mark", "0", ["1e-3", "1e-3", "1e-3"])
    );
    let m = load(&chain().replace("</robot>", &welded), VARIANT).unwrap();
    assert_eq!(m.warnings.len(), 2, "{:?}", m.warnings);
    for (w, link) in m.warnings.iter().zip(["plate", "mark"]) {
        assert!(w.contains(&format!("link `{link}`")) && w.contains("welded to the world"), "{w}");
    }
    assert_eq!(m.nq(), 4);
    // The same plate moved by the base is part of body `a`: an error there.
    let moved = welded
        .replace("<parent link=\"world\"/><child link=\"plate\"/>", "<parent link=\"a\"/><child link=\"plate\"/>");
    let e = err(&chain().replace("</robot>", &moved), VARIANT);
    assert!(e.contains("link `plate`") && e.contains("of the body it belongs to (`a`)"), "{e}");
}

#[test]
fn repair_inertia_keeps_a_repair_beyond_round_off_with_a_warning() {
    // d: (0.1, 0.1, 0.25), a triangle deficit of 0.05, closed to (0.125, 0.125, 0.25):
    // a change of 0.1 of d's largest moment, far beyond round-off.
    let urdf = chain_of(&[link("a"), link("b"), link("c"), link_with("d", "1", ["0.1", "0.1", "0.25"])].concat());
    let e = err(&urdf, VARIANT);
    assert!(e.contains("link `d`") && e.contains("repair_inertia = [\"d\"]"), "{e}");
    for patterns in ["[\"d\"]", "[\"?\"]"] {
        let m = load(&urdf, &repairing(patterns)).unwrap();
        assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
        let w = &m.warnings[0];
        assert!(w.starts_with("t.urdf:") && w.contains("link `d`") && w.contains("`repair_inertia` entry"), "{w}");
        assert!(
            w.contains("repaired to (1.250e-1, 1.250e-1, 2.500e-1)") && w.contains("1.00e-1 of the largest"),
            "{w}"
        );
        let about_com = m.bodies[3].inertia.inertia_about_com();
        let diagonal = [about_com[(0, 0)], about_com[(1, 1)], about_com[(2, 2)]];
        assert!(diagonal.iter().zip([0.125, 0.125, 0.25]).all(|(x, y)| (x - y).abs() < 1e-15), "{about_com}");
    }
}

#[test]
fn an_inertia_on_a_massless_link_is_dropped_when_it_is_round_off_of_its_body() {
    // A massless frame fixed to d (0.1 kg·m²) carrying 1e-6 kg·m²: 1e-5 of d.
    let frame = format!(
        "{}  <joint name=\"frame_joint\" type=\"fixed\"><parent link=\"d\"/><child link=\"frame\"/></joint>\n</robot>",
        link_with("frame", "0", ["1e-6", "1e-6", "1e-6"])
    );
    let m = load(&chain().replace("</robot>", &frame), VARIANT).unwrap();
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("link `frame`: inertia has zero mass but an inertia")
            && m.warnings[0].contains("dropped as round-off")
    );
    // Against the body: exactly d's inertia, the frame's dropped.
    assert_eq!(m.bodies[3].inertia.inertia_about_com()[(0, 0)], 0.1);
    // 1e-3 is 1e-2 of d: an error naming the way out.
    let e = err(&chain().replace("</robot>", &frame.replace("1e-6", "1e-3")), VARIANT);
    assert!(e.contains("zero mass with a non-zero inertia") && e.contains("repair_inertia = [\"frame\"]"), "{e}");
}

#[test]
fn a_variant_coupling_may_set_a_mimic_s_cable() {
    let urdf = corpus().into_iter().find(|c| c.0 == "lock_a_mimic_alone").unwrap().1;
    let v = "name = \"t\"\nurdf = \"t.urdf\"\n[[base]]\njoint = \"base\"\nstiffness = 1.0\ndamping = 0.0\n";
    let m = load(&urdf, v).unwrap();
    assert_eq!(m.couplings.len(), 1);
    assert!(matches!(m.couplings[0].cable_source, rns_controller::model::CableSource::FromInertia { .. }));
    let v2 = format!("{v}[[coupling]]\njoint = \"f2\"\ncable = {{ stiffness = 50.0, damping = 0.5 }}\n");
    let m = load(&urdf, &v2).unwrap();
    assert_eq!(m.couplings[0].cable.unwrap().stiffness, 50.0);
    assert_eq!(m.couplings[0].cable_source, rns_controller::model::CableSource::Variant);
    assert_eq!(m.couplings[0].origin, rns_controller::model::CouplingOrigin::Mimic);
    // Locking the mimic with its source drops the coupling.
    let m = load(&urdf, &v.replace("[[base]]", "lock = [\"f*\"]\n[[base]]")).unwrap();
    assert!(m.couplings.is_empty() && m.locked.len() == 2, "{:?}", m.locked);
}

#[test]
fn a_urdf_floating_joint_can_be_locked_and_replaced_by_declared_base_coordinates() {
    let urdf = floating_chain().replace("<robot name=\"t\">\n", "<robot name=\"t\">\n  <link name=\"world\"/>\n  <joint name=\"free\" type=\"floating\"><parent link=\"world\"/><child link=\"a\"/></joint>\n");
    let e = err(&urdf, DECLARED);
    assert!(e.contains("joint `free`") && e.contains("not supported") && e.contains("lock it"), "{e}");
    let m =
        load(&urdf, &DECLARED.replace("[[base]]\njoint = \"roll\"", "lock = [\"free\"]\n[[base]]\njoint = \"roll\""))
            .unwrap();
    assert_eq!(m.joint_names(), ["roll", "pitch", "j1", "j2", "j3"]);
}

#[test]
fn variant_names_a_joint_the_urdf_lacks() {
    let e = err(&chain(), &VARIANT.replace(r#"arm = ["j1", "j2"]"#, r#"arm = ["j1", "j22"]"#));
    assert!(e.contains("t.toml:8:") && e.contains("unknown joint `j22`") && e.contains("did you mean `j2`"), "{e}");
}

#[test]
fn coupling_naming_an_unknown_joint() {
    let v = format!("{VARIANT}\n[[coupling]]\njoint = \"j3\"\nsources = {{ j9 = -1.0 }}\n");
    let e = err(&chain(), &v.replace("other = [\"j3\"]", ""));
    assert!(e.contains("t.toml") && e.contains("coupling[0].sources.j9") && e.contains("unknown joint `j9`"), "{e}");
}

#[test]
fn groups_that_overlap() {
    let e = err(&chain(), &VARIANT.replace(r#"other = ["j3"]"#, r#"other = ["j3", "j2"]"#));
    assert!(e.contains("t.toml") && e.contains("j2") && e.contains("arm") && e.contains("other"), "{e}");
}

#[test]
fn group_containing_a_coupled_joint() {
    let v = format!("{}\n[[coupling]]\njoint = \"j3\"\nsources = {{ j2 = -1.0 }}\n", VARIANT);
    let e = err(&chain(), &v);
    assert!(e.contains("t.toml:9:") && e.contains("j3") && e.contains("coupled"), "{e}");
}

#[test]
fn base_coordinate_that_is_not_root_most() {
    let e = err(&chain(), &VARIANT.replace("joint = \"base\"", "joint = \"j1\""));
    assert!(e.contains("base[0].joint") && e.contains("first 1 joints") && e.contains("declare"), "{e}");
}

#[test]
fn unknown_override_link_and_unknown_group() {
    let v: VariantFile = toml::from_str(VARIANT).unwrap();
    let ov = ModelOverrides { unmodelled: vec!["hnad".into()], ..Default::default() };
    let e = Model::from_strings(&chain(), Path::new("t.urdf"), &v, Path::new("t.toml"), &ov).unwrap_err().to_string();
    assert!(e.contains("unmodelled") && e.contains("unknown link `hnad`"), "{e}");
    let m = load(&chain(), VARIANT).unwrap();
    let e = m.group("amr").unwrap_err().to_string();
    assert!(e.contains("unknown group `amr`") && e.contains("did you mean `arm`"), "{e}");
}

#[test]
fn missing_files_name_the_path() {
    let e = Model::load("/nonexistent/robot.toml").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/robot.toml") && e.contains("cannot read"), "{e}");
}
