//! A light XML pass over a URDF before urdf-rs reads it: source positions,
//! located attribute errors, and the elements the model never needs taken out.
//!
//! urdf-rs (serde over an XML tree) reports neither lines nor which element
//! failed, stops at the first problem, and fails a whole load on elements
//! that only a viewer uses (a `<texture/>` without `filename` gives
//! "custom: missing field 'filename'"). So this pass, with roxmltree:
//!
//! 1. parses the XML (a syntax error is returned with its line and column);
//! 2. records where every top-level `<link>` and `<joint>` is, and where
//!    their child elements are, so later errors name the line;
//! 3. checks every attribute urdf-rs would read (required ones present,
//!    numbers that parse, three components for vectors) and that each
//!    element it reads once appears once (a second `<origin>` of a joint is
//!    urdf-rs's unlocated "duplicate field `origin`"), and returns *all*
//!    such errors at once, each located;
//! 4. blanks out what the model never reads: `<visual>` and `<collision>` of
//!    links (so meshes that do not exist, materials and textures never fail a
//!    load), `<calibration>`, `<dynamics>` and `<safety_controller>` of
//!    joints, and every top-level element other than `<link>` and `<joint>`
//!    (`<material>`, `<gazebo>`, `<transmission>`, ...). Blanking replaces
//!    each byte by a space and keeps line breaks, so the text urdf-rs reads
//!    has the same lines and columns as the file.
//!
//! Two mistakes of real URDFs are caught here: an unexpanded xacro file (an
//! error naming the command that expands it, instead of "unknown link" for
//! every link its macros would make), and a part of a link or joint written
//! directly under `<robot>`, e.g. an `<inertial>` after a link closed early
//! (`<link name="l"/>`), which URDF readers ignore: a warning, since the
//! model then lacks what the author wrote.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Location, ModelError};

/// Children of a `<link>` that the model reads; the others are blanked.
const LINK_KEEP: &[&str] = &["inertial"];
/// Children of a `<joint>` that the model reads.
const JOINT_KEEP: &[&str] = &["origin", "parent", "child", "axis", "limit", "mimic"];
const JOINT_TYPES: &[&str] = &["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];
/// Elements that belong inside a `<link>` (or its `<inertial>`, `<visual>`, `<collision>`).
const LINK_PARTS: &[&str] = &["inertial", "visual", "collision", "mass", "inertia", "geometry"];
/// Elements that belong inside a `<joint>`.
const JOINT_PARTS: &[&str] =
    &["axis", "limit", "parent", "child", "mimic", "dynamics", "calibration", "safety_controller"];

/// Line and column (1-based) of an element's start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Pos {
    line: usize,
    column: usize,
}

/// Where a `<link>` or `<joint>` is and where each of its descendants is (first of each tag).
#[derive(Clone, Debug)]
struct Element {
    pos: Pos,
    children: Vec<(String, Pos)>,
}

/// The URDF text with its source positions, after the checks of this pass.
#[derive(Clone, Debug)]
pub struct UrdfSource {
    file: PathBuf,
    /// Where `<robot>` starts: the place of errors about the whole tree.
    robot: Pos,
    stripped: String,
    links: HashMap<String, Vec<Element>>,
    joints: HashMap<String, Vec<Element>>,
    /// What the model will not read although the author wrote it, located.
    warnings: Vec<String>,
}

impl UrdfSource {
    /// Parse, index, check and strip. Every error found is returned.
    pub fn scan(file: &Path, text: &str) -> Result<UrdfSource, Vec<ModelError>> {
        let options = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
        let doc = match roxmltree::Document::parse_with_options(text, options) {
            Ok(d) => d,
            Err(e) => {
                let p = e.pos();
                let hint = match &e {
                    roxmltree::Error::UnknownNamespace(prefix, _) if prefix == "xacro" => EXPAND,
                    _ => "",
                };
                return Err(vec![ModelError::UrdfParse {
                    at: Location::at(file, p.row as usize, p.col as usize),
                    message: format!("XML: {e}{hint}"),
                }]);
            }
        };
        let mut scan = Scan { file, doc: &doc, errors: Vec::new(), blank: Vec::new(), warnings: Vec::new() };
        let root = doc.root_element();
        if let Some(x) = root.descendants().find(|n| is_xacro(n)) {
            return Err(vec![ModelError::UrdfParse {
                at: scan.loc(x),
                message: format!(
                    "<{}:{}> is xacro, not URDF{EXPAND}",
                    x.tag_name().namespace().and_then(|ns| x.lookup_prefix(ns)).unwrap_or("xacro"),
                    x.tag_name().name()
                ),
            }]);
        }
        if root.tag_name().name() != "robot" {
            scan.errors.push(ModelError::UrdfParse {
                at: scan.loc(root),
                message: format!("the root element is <{}>, expected <robot>", root.tag_name().name()),
            });
            return Err(scan.errors);
        }
        let version_1_2 = urdf_version_at_least_1_2(root.attribute("version"));
        let mut links: HashMap<String, Vec<Element>> = HashMap::new();
        let mut joints: HashMap<String, Vec<Element>> = HashMap::new();
        for node in root.children().filter(|n| n.is_element()) {
            match node.tag_name().name() {
                "link" => {
                    if let Some(name) = scan.name_of(node, "link") {
                        scan.check_link(node, &name);
                        links.entry(name).or_default().push(scan.element(node));
                    }
                    scan.blank_children_except(node, LINK_KEEP);
                }
                "joint" => {
                    if let Some(name) = scan.name_of(node, "joint") {
                        scan.check_joint(node, &name, version_1_2);
                        joints.entry(name).or_default().push(scan.element(node));
                    }
                    scan.blank_children_except(node, JOINT_KEEP);
                }
                tag => {
                    scan.stray(node, tag);
                    scan.blank.push(node.range());
                }
            }
        }
        if !scan.errors.is_empty() {
            return Err(scan.errors);
        }
        let stripped = blank_out(text, &scan.blank);
        let (robot, warnings) = (scan.pos(root), scan.warnings);
        Ok(UrdfSource { file: file.to_path_buf(), robot, stripped, links, joints, warnings })
    }

    /// Located warnings: parts of links or joints outside them (ignored).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The URDF with unused elements blanked (same lines and columns as the file).
    pub fn stripped(&self) -> &str {
        &self.stripped
    }

    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The whole file.
    pub fn whole(&self) -> Location {
        Location::file(&self.file)
    }

    /// The `<robot>` element: errors about the whole tree.
    pub fn robot(&self) -> Location {
        Location::at(&self.file, self.robot.line, self.robot.column)
    }

    /// An error of urdf-rs, after this pass found none: located at the
    /// position its message gives (`... at 27:112`), else at `<robot>`, on one line.
    pub fn urdf_rs_error(&self, message: &str) -> ModelError {
        let one_line = message.split_whitespace().collect::<Vec<_>>().join(" ");
        let at = one_line
            .rsplit_once(" at ")
            .and_then(|(_, pos)| pos.split_once(':'))
            .and_then(|(l, c)| {
                Some((l.trim().parse().ok()?, c.trim().trim_end_matches(|x: char| !x.is_ascii_digit()).parse().ok()?))
            })
            .map(|(l, c)| Location::at(&self.file, l, c))
            .unwrap_or_else(|| self.robot());
        ModelError::UrdfParse { at, message: one_line }
    }

    fn locate(&self, e: Option<&Element>, tag: Option<&str>) -> Location {
        let Some(e) = e else { return self.robot() };
        let pos = tag.and_then(|t| e.children.iter().find(|(c, _)| c == t).map(|(_, p)| *p)).unwrap_or(e.pos);
        Location::at(&self.file, pos.line, pos.column)
    }

    /// The (first) `<link name=...>` element.
    pub fn link(&self, name: &str) -> Location {
        self.locate(self.links.get(name).and_then(|v| v.first()), None)
    }

    /// A descendant `<tag>` of the link (e.g. `inertia`), else the link itself.
    pub fn link_child(&self, name: &str, tag: &str) -> Location {
        self.locate(self.links.get(name).and_then(|v| v.first()), Some(tag))
    }

    /// The (first) `<joint name=...>` element.
    pub fn joint(&self, name: &str) -> Location {
        self.locate(self.joints.get(name).and_then(|v| v.first()), None)
    }

    /// A descendant `<tag>` of the joint (e.g. `mimic`), else the joint itself.
    pub fn joint_child(&self, name: &str, tag: &str) -> Location {
        self.locate(self.joints.get(name).and_then(|v| v.first()), Some(tag))
    }

    /// Every definition of a link after the first (duplicates).
    pub fn link_duplicates(&self, name: &str) -> Vec<Location> {
        self.duplicates(self.links.get(name))
    }

    /// Every definition of a joint after the first (duplicates).
    pub fn joint_duplicates(&self, name: &str) -> Vec<Location> {
        self.duplicates(self.joints.get(name))
    }

    fn duplicates(&self, v: Option<&Vec<Element>>) -> Vec<Location> {
        v.map(|v| v.iter().skip(1).map(|e| Location::at(&self.file, e.pos.line, e.pos.column)).collect())
            .unwrap_or_default()
    }
}

/// URDF 1.2 changed the defaults of `<limit>` (urdf-rs follows the `version` attribute).
fn urdf_version_at_least_1_2(v: Option<&str>) -> bool {
    let parse = |v: &str| -> Option<(u32, u32)> {
        let (a, b) = v.trim().split_once('.')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    };
    v.and_then(parse).is_some_and(|(major, minor)| (major, minor) >= (1, 2))
}

/// `text` with every byte in `ranges` replaced by a space, line breaks kept.
fn blank_out(text: &str, ranges: &[std::ops::Range<usize>]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for r in ranges {
        for b in &mut bytes[r.clone()] {
            if *b != b'\n' && *b != b'\r' {
                *b = b' ';
            }
        }
    }
    // Only whole elements are blanked and all replacements are ASCII, so the
    // result is valid UTF-8; fall back to the original text if it were not.
    String::from_utf8(bytes).unwrap_or_else(|_| text.to_string())
}

/// What to do with a xacro file.
const EXPAND: &str =
    ": expand the file first (`xacro robot.urdf.xacro > robot.urdf`; models/README.md, \"Bring your own robot\")";

/// An element of the xacro namespace (whatever its prefix).
fn is_xacro(n: &roxmltree::Node<'_, '_>) -> bool {
    n.is_element() && n.tag_name().namespace().is_some_and(|ns| ns.trim_end_matches('/').ends_with("wiki/xacro"))
}

struct Scan<'a, 'input> {
    file: &'a Path,
    doc: &'a roxmltree::Document<'input>,
    errors: Vec<ModelError>,
    blank: Vec<std::ops::Range<usize>>,
    warnings: Vec<String>,
}

/// Which element an attribute error is reported against.
#[derive(Clone, Copy)]
enum Owner<'n> {
    Link(&'n str),
    Joint(&'n str),
}

impl<'input> Scan<'_, 'input> {
    fn pos(&self, node: roxmltree::Node<'_, 'input>) -> Pos {
        let p = self.doc.text_pos_at(node.range().start);
        Pos { line: p.row as usize, column: p.col as usize }
    }

    fn loc(&self, node: roxmltree::Node<'_, 'input>) -> Location {
        let p = self.pos(node);
        Location::at(self.file, p.line, p.column)
    }

    fn element(&self, node: roxmltree::Node<'_, 'input>) -> Element {
        let mut children: Vec<(String, Pos)> = Vec::new();
        for d in node.descendants().skip(1).filter(|n| n.is_element()) {
            let tag = d.tag_name().name();
            if !children.iter().any(|(t, _)| t == tag) {
                children.push((tag.to_string(), self.pos(d)));
            }
        }
        Element { pos: self.pos(node), children }
    }

    /// A warning for a top-level `<tag>` that belongs inside a link or a
    /// joint, naming the element before it when that one is empty (closed early).
    fn stray(&mut self, node: roxmltree::Node<'_, 'input>, tag: &str) {
        let owner = if tag == "origin" {
            "a <joint> or a link's <inertial>"
        } else if LINK_PARTS.contains(&tag) {
            "a <link>"
        } else if JOINT_PARTS.contains(&tag) {
            "a <joint>"
        } else {
            return;
        };
        let mut text =
            format!("{}: <{tag}> directly under <robot> is ignored: it belongs inside {owner}", self.loc(node));
        if let Some(prev) = node.prev_sibling_element().filter(|p| ["link", "joint"].contains(&p.tag_name().name())) {
            if !prev.children().any(|c| c.is_element()) {
                let (what, name) = (prev.tag_name().name(), prev.attribute("name").unwrap_or(""));
                let line = self.pos(prev).line;
                text += &format!(
                    "; the <{what} name=\"{name}\"> before it (line {line}) is empty: was it closed early (`<{what} .../>`)?"
                );
            }
        }
        self.warnings.push(text);
    }

    fn name_of(&mut self, node: roxmltree::Node<'_, 'input>, what: &str) -> Option<String> {
        match node.attribute("name") {
            Some(n) if !n.trim().is_empty() => Some(n.to_string()),
            _ => {
                self.errors.push(ModelError::UrdfParse {
                    at: self.loc(node),
                    message: format!("<{what}> without a `name` attribute"),
                });
                None
            }
        }
    }

    fn blank_children_except(&mut self, node: roxmltree::Node<'_, 'input>, keep: &[&str]) {
        for c in node.children().filter(|n| n.is_element()) {
            if !keep.contains(&c.tag_name().name()) {
                self.blank.push(c.range());
            }
        }
    }

    fn error(&mut self, owner: Owner<'_>, node: roxmltree::Node<'_, 'input>, message: String) {
        let at = self.loc(node);
        self.errors.push(match owner {
            Owner::Link(link) => ModelError::Link { at, link: link.to_string(), message },
            Owner::Joint(joint) => ModelError::Joint { at, joint: joint.to_string(), message },
        });
    }

    fn child<'n>(node: roxmltree::Node<'n, 'input>, tag: &str) -> Option<roxmltree::Node<'n, 'input>> {
        node.children().find(|c| c.is_element() && c.tag_name().name() == tag)
    }

    /// A numeric attribute: `required` says whether a missing one is an
    /// error; limits may be infinite (URDF 1.2 defaults), other numbers not.
    fn number(&mut self, owner: Owner<'_>, node: roxmltree::Node<'_, 'input>, attr: &str, required: bool) {
        let tag = node.tag_name().name().to_string();
        let infinite_ok = tag == "limit";
        match node.attribute(attr) {
            None if required => self.error(owner, node, format!("<{tag}> needs the attribute `{attr}`")),
            Some(v) => match v.trim().parse::<f64>() {
                Ok(x) if crate::error::in_range(x) || (infinite_ok && !x.is_nan()) => {}
                Ok(x) if x.is_finite() => self.error(
                    owner,
                    node,
                    format!("<{tag}> {attr}=\"{v}\" is beyond ±{:e} (SI units)", crate::error::MAX_MAGNITUDE),
                ),
                Ok(_) => self.error(owner, node, format!("<{tag}> {attr}=\"{v}\" is not a finite number")),
                Err(_) => self.error(owner, node, format!("<{tag}> {attr}=\"{v}\" is not a number")),
            },
            None => {}
        }
    }

    /// A three-component vector attribute (`xyz`, `rpy`): finite numbers.
    fn vector(&mut self, owner: Owner<'_>, node: roxmltree::Node<'_, 'input>, attr: &str, required: bool) {
        let tag = node.tag_name().name().to_string();
        match node.attribute(attr) {
            None if required => self.error(owner, node, format!("<{tag}> needs the attribute `{attr}`")),
            None => {}
            Some(v) => {
                let parts: Vec<Option<f64>> =
                    v.split_whitespace().map(|p| p.parse::<f64>().ok().filter(|x| x.is_finite())).collect();
                if parts.len() != 3 || parts.iter().any(Option::is_none) {
                    self.error(owner, node, format!("<{tag}> {attr}=\"{v}\" is not three finite numbers"));
                } else if !parts.iter().flatten().all(|x| crate::error::in_range(*x)) {
                    let m = crate::error::MAX_MAGNITUDE;
                    self.error(owner, node, format!("<{tag}> {attr}=\"{v}\" has a component beyond ±{m:e} (SI units)"));
                }
            }
        }
    }

    fn origin(&mut self, owner: Owner<'_>, parent: roxmltree::Node<'_, 'input>) {
        if let Some(o) = Self::child(parent, "origin") {
            self.vector(owner, o, "xyz", false);
            self.vector(owner, o, "rpy", false);
        }
    }

    /// Each of `tags` at most once among `node`'s children (urdf-rs reads one of each).
    fn once(&mut self, owner: Owner<'_>, node: roxmltree::Node<'_, 'input>, tags: &[&str]) {
        for tag in tags {
            let second = node.children().filter(|c| c.is_element() && c.tag_name().name() == *tag).nth(1);
            if let Some(c) = second {
                self.error(owner, c, format!("more than one <{tag}>"));
            }
        }
        for c in node.children().filter(|c| c.is_element() && ["link", "joint", "robot"].contains(&c.tag_name().name()))
        {
            let what = match owner {
                Owner::Link(_) => "link",
                Owner::Joint(_) => "joint",
            };
            self.error(owner, c, format!("<{}> inside a <{what}>", c.tag_name().name()));
        }
    }

    fn check_link(&mut self, node: roxmltree::Node<'_, 'input>, name: &str) {
        let owner = Owner::Link(name);
        let inertials: Vec<_> =
            node.children().filter(|c| c.is_element() && c.tag_name().name() == "inertial").collect();
        if inertials.len() > 1 {
            self.error(owner, inertials[1], "more than one <inertial>".into());
        }
        let Some(ine) = inertials.first().copied() else { return };
        self.once(owner, ine, &["origin", "mass", "inertia"]);
        self.origin(owner, ine);
        match Self::child(ine, "mass") {
            Some(m) => self.number(owner, m, "value", true),
            None => self.error(owner, ine, "<inertial> without <mass>".into()),
        }
        match Self::child(ine, "inertia") {
            Some(i) => {
                for a in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"] {
                    self.number(owner, i, a, true);
                }
            }
            None => self.error(owner, ine, "<inertial> without <inertia>".into()),
        }
    }

    fn check_joint(&mut self, node: roxmltree::Node<'_, 'input>, name: &str, version_1_2: bool) {
        let owner = Owner::Joint(name);
        self.once(owner, node, JOINT_KEEP);
        match node.attribute("type") {
            None => self.error(owner, node, "<joint> needs the attribute `type`".into()),
            Some(t) if !JOINT_TYPES.contains(&t) => self.error(
                owner,
                node,
                format!("type=\"{t}\" is not a URDF joint type (one of {})", JOINT_TYPES.join(", ")),
            ),
            Some(_) => {}
        }
        for tag in ["parent", "child"] {
            match Self::child(node, tag) {
                Some(c) if c.attribute("link").is_some() => {}
                Some(c) => self.error(owner, c, format!("<{tag}> needs the attribute `link`")),
                None => self.error(owner, node, format!("<joint> without <{tag}>")),
            }
        }
        self.origin(owner, node);
        if let Some(a) = Self::child(node, "axis") {
            self.vector(owner, a, "xyz", true);
        }
        if let Some(l) = Self::child(node, "limit") {
            for a in ["lower", "upper", "effort"] {
                self.number(owner, l, a, false);
            }
            // Before URDF 1.2 `velocity` has no default (urdf-rs, urdfdom).
            self.number(owner, l, "velocity", !version_1_2);
        }
        if let Some(m) = Self::child(node, "mimic") {
            if m.attribute("joint").is_none() {
                self.error(owner, m, "<mimic> needs the attribute `joint`".into());
            }
            self.number(owner, m, "multiplier", false);
            self.number(owner, m, "offset", false);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const URDF: &str = r#"<?xml version="1.0"?>
<robot name="r">
  <material name="skin"><texture/></material>
  <link name="a">
    <visual><geometry><mesh filename="package://none/a.dae"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
  <link name="b"/>
  <joint name="j" type="revolute">
    <parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
    <safety_controller soft_lower_limit="x"/>
  </joint>
  <gazebo><anything/></gazebo>
</robot>
"#;

    #[test]
    fn positions_and_stripping_keep_lines() {
        let s = UrdfSource::scan(Path::new("r.urdf"), URDF).unwrap();
        assert_eq!(s.link("a").line, Some(4));
        assert_eq!(s.link_child("a", "inertia").line, Some(6));
        assert_eq!(s.joint("j").line, Some(9));
        assert_eq!(s.joint_child("j", "limit").line, Some(11));
        assert_eq!(s.stripped().lines().count(), URDF.lines().count());
        assert!(!s.stripped().contains("texture") && !s.stripped().contains("mesh"));
        assert!(!s.stripped().contains("safety_controller") && !s.stripped().contains("gazebo"));
        assert!(urdf_rs::read_from_string(s.stripped()).is_ok());
        // urdf-rs alone fails on the texture without a filename.
        assert!(urdf_rs::read_from_string(URDF).is_err());
    }

    #[test]
    fn every_attribute_error_is_reported_with_its_line() {
        let bad = URDF.replace(r#"ixx="1""#, r#"ixx="one""#).replace(r#"xyz="0 0 1""#, r#"xyz="0 1""#);
        let e = UrdfSource::scan(Path::new("r.urdf"), &bad).unwrap_err();
        let text: Vec<String> = e.iter().map(|e| e.to_string()).collect();
        assert_eq!(text.len(), 2, "{text:?}");
        assert!(text[0].starts_with("r.urdf:6:") && text[0].contains("ixx=\"one\""), "{}", text[0]);
        assert!(text[1].starts_with("r.urdf:10:") && text[1].contains("joint `j`"), "{}", text[1]);
    }

    #[test]
    fn parts_outside_their_element_are_located_warnings() {
        let early = URDF.replace(
            "  <link name=\"b\"/>\n",
            "  <link name=\"b\"/>\n    <inertial><mass value=\"1\"/></inertial>\n    <origin xyz=\"0 0 1\"/>\n",
        );
        let s = UrdfSource::scan(Path::new("r.urdf"), &early).unwrap();
        assert_eq!(s.warnings().len(), 2, "{:?}", s.warnings());
        let w = &s.warnings()[0];
        assert!(
            w.starts_with("r.urdf:9:5: <inertial> directly under <robot> is ignored: it belongs inside a <link>"),
            "{w}"
        );
        assert!(w.contains("the <link name=\"b\"> before it (line 8) is empty: was it closed early"), "{w}");
        let w = &s.warnings()[1];
        assert!(w.starts_with("r.urdf:10:5: <origin> directly under <robot>") && !w.contains("closed early"), "{w}");
        // What URDF allows at the top level, or a viewer's element, is no warning.
        assert!(UrdfSource::scan(Path::new("r.urdf"), URDF).unwrap().warnings().is_empty());
    }

    #[test]
    fn an_unexpanded_xacro_file_says_so() {
        let xacro =
            URDF.replace("<robot name=\"r\">", "<robot name=\"r\" xmlns:x=\"http://www.ros.org/wiki/xacro\">").replace(
                "  <link name=\"b\"/>",
                "  <x:macro name=\"m\" params=\"n\"><link name=\"${n}\"/></x:macro>\n  <x:m n=\"b\"/>",
            );
        let e = UrdfSource::scan(Path::new("r.urdf"), &xacro).unwrap_err();
        assert_eq!(e.len(), 1, "{e:?}");
        let text = e[0].to_string();
        assert!(text.starts_with("r.urdf:8:3: not a valid URDF: <x:macro> is xacro, not URDF"), "{text}");
        assert!(text.contains("xacro robot.urdf.xacro > robot.urdf"), "{text}");
        // Without the namespace declaration the XML itself fails; the hint is the same.
        let undeclared =
            URDF.replace("  <link name=\"b\"/>", "  <xacro:property name=\"m\" value=\"1\"/>\n  <link name=\"b\"/>");
        let e = UrdfSource::scan(Path::new("r.urdf"), &undeclared).unwrap_err();
        let text = e[0].to_string();
        assert!(
            text.starts_with("r.urdf:8:") && text.contains("'xacro'") && text.contains("expand the file first"),
            "{text}"
        );
    }

    #[test]
    fn xml_syntax_errors_have_a_line() {
        let e = UrdfSource::scan(Path::new("r.urdf"), "<robot>\n<link name='a'>\n</robot>").unwrap_err();
        assert!(e[0].to_string().starts_with("r.urdf:3:"), "{}", e[0]);
    }
}
