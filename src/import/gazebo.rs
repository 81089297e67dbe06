//! Gazebo worlds (SDF 1.4–1.9): every model's collision geometry at its pose, projected on
//! the ground plane.
//!
//! Poses compose `world ← model ← link ← collision` (each `<pose>` is `x y z roll pitch yaw`,
//! the rotation `Rz(yaw)·Ry(pitch)·Rx(roll)`, relative to the parent element; a pose that
//! names another frame is read relative to its parent and reported). A world saved from a
//! running simulation carries a `<state>` whose model poses replace those of the models.
//! Nested models compose the same way. Footprints:
//!
//! - `<cylinder>` (axis along its local z): the regular polygon *circumscribing* its circle
//!   (so collisions are judged conservatively), with at least 8 sides and enough that the
//!   polygon's corners stick out by at most 1 cm (at most 32 sides); a tilted cylinder gives
//!   the convex hull of both end polygons;
//! - `<box>`: the convex hull of its eight corners;
//! - `<sphere>`: the circumscribing polygon of its equator;
//! - `<polyline>` (points and a height, extruded along local z): the polygon as written when
//!   upright, else the convex hull of its two ends.
//!
//! Geometry entirely below 1 cm or above 2 m (the robot's height band) is skipped, as are
//! planes (the ground), meshes, heightmaps and `<include>`d models (their files are not
//! resolved); every skip is reported in [`GazeboWorld::skipped`].

use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Vector3};
use roxmltree::{Document, Node};

use super::ImportError;
use crate::geometry::convex_hull;

/// Geometry whose top is below this height (m) lies on the ground and is skipped.
pub const MIN_OBSTACLE_TOP: f64 = 0.01;

/// Geometry whose bottom is above this height (m) is above the robot and is skipped.
pub const MAX_OBSTACLE_BOTTOM: f64 = 2.0;

/// An obstacle footprint from a world file.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedObstacle {
    /// `model` or `model/collision` when the model has several collision elements.
    pub name: String,
    /// The footprint polygon (m), world frame.
    pub polygon: Vec<[f64; 2]>,
}

/// What [`read_gazebo`] found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GazeboWorld {
    /// The obstacles.
    pub obstacles: Vec<ImportedObstacle>,
    /// Geometry not imported, each with the reason (`model 'ground_plane': plane (the ground)`).
    pub skipped: Vec<String>,
    /// Models read.
    pub models: usize,
}

#[derive(Clone, Copy)]
struct Pose {
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Pose {
    fn identity() -> Self {
        Self {
            r: Matrix3::identity(),
            t: Vector3::zeros(),
        }
    }
    fn then(&self, child: &Pose) -> Pose {
        Pose {
            r: self.r * child.r,
            t: self.t + self.r * child.t,
        }
    }
    fn apply(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.r * p + self.t
    }
}

struct Reader<'a> {
    file: &'a Path,
    doc: &'a Document<'a>,
    out: GazeboWorld,
}

impl Reader<'_> {
    fn at(&self, node: Node, what: &str) -> String {
        let pos = self.doc.text_pos_at(node.range().start);
        format!("line {}: {what}", pos.row)
    }

    fn err(&self, node: Node, what: &str, message: impl Into<String>) -> ImportError {
        ImportError::invalid(self.file, self.at(node, what), message)
    }

    fn numbers(&self, node: Node, what: &str, n: usize) -> Result<Vec<f64>, ImportError> {
        let text = node.text().unwrap_or("");
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                self.err(
                    node,
                    what,
                    format!("expected {n} numbers, got `{}`", text.trim()),
                )
            })?;
        if v.len() != n || v.iter().any(|x| !x.is_finite()) {
            return Err(self.err(
                node,
                what,
                format!("expected {n} finite numbers, got `{}`", text.trim()),
            ));
        }
        Ok(v)
    }

    fn pose_of(&mut self, element: Node, what: &str) -> Result<Pose, ImportError> {
        let Some(p) = child(element, "pose") else {
            return Ok(Pose::identity());
        };
        let frame = p
            .attribute("frame")
            .or_else(|| p.attribute("relative_to"))
            .unwrap_or("");
        if !frame.is_empty() {
            let at = self.at(p, what);
            self.out.skipped.push(format!(
                "{at}: pose relative to frame '{frame}' read relative to its parent element"
            ));
        }
        let v = self.numbers(p, &format!("{what} <pose>"), 6)?;
        Ok(Pose {
            r: *Rotation3::from_euler_angles(v[3], v[4], v[5]).matrix(),
            t: Vector3::new(v[0], v[1], v[2]),
        })
    }

    fn positive(&self, parent: Node, tag: &str, what: &str) -> Result<f64, ImportError> {
        let node =
            child(parent, tag).ok_or_else(|| self.err(parent, what, format!("missing <{tag}>")))?;
        let v = self.numbers(node, &format!("{what} <{tag}>"), 1)?[0];
        if v <= 0.0 {
            return Err(self.err(
                node,
                &format!("{what} <{tag}>"),
                format!("must be > 0 (m), got {v}"),
            ));
        }
        Ok(v)
    }

    fn model(
        &mut self,
        model: Node,
        parent: &Pose,
        state: &[(String, Pose)],
    ) -> Result<(), ImportError> {
        self.out.models += 1;
        let name = model.attribute("name").unwrap_or("unnamed").to_string();
        let what = format!("model '{name}'");
        let pose = match state.iter().find(|(n, _)| *n == name) {
            Some((_, p)) => *p,
            None => parent.then(&self.pose_of(model, &what)?),
        };
        let collisions: Vec<(Node, Node)> = model
            .children()
            .filter(|n| n.has_tag_name("link"))
            .flat_map(|l| {
                l.children()
                    .filter(|c| c.has_tag_name("collision"))
                    .map(move |c| (l, c))
            })
            .collect();
        let several = collisions.len() > 1;
        for (link, collision) in collisions {
            let lname = link.attribute("name").unwrap_or("link");
            let cname = collision.attribute("name").unwrap_or("collision");
            let lwhat = format!("{what} link '{lname}'");
            let cwhat = format!("{lwhat} collision '{cname}'");
            let lp = self.pose_of(link, &lwhat)?;
            let cp = self.pose_of(collision, &cwhat)?;
            let world = pose.then(&lp).then(&cp);
            let obstacle = if several {
                format!("{name}/{cname}")
            } else {
                name.clone()
            };
            let Some(geometry) = child(collision, "geometry") else {
                return Err(self.err(collision, &cwhat, "missing <geometry>"));
            };
            self.geometry(geometry, &world, &obstacle, &cwhat)?;
        }
        for nested in model.children().filter(|n| n.has_tag_name("model")) {
            self.model(nested, &pose, &[])?;
        }
        for include in model.children().filter(|n| n.has_tag_name("include")) {
            let at = self.at(include, &what);
            self.out.skipped.push(format!(
                "{at}: <include> not resolved (its model file is not read)"
            ));
        }
        Ok(())
    }

    fn geometry(
        &mut self,
        g: Node,
        pose: &Pose,
        name: &str,
        what: &str,
    ) -> Result<(), ImportError> {
        let Some(shape) = g.children().find(Node::is_element) else {
            return Err(self.err(g, what, "empty <geometry>"));
        };
        let tag = shape.tag_name().name();
        let gwhat = format!("{what} <{tag}>");
        // 3-D points whose ground projection's hull is the footprint (or, for an upright
        // polyline, the polygon itself).
        let mut polygons: Vec<(Vec<Vector3<f64>>, bool)> = Vec::new();
        match tag {
            "cylinder" => {
                let r = self.positive(shape, "radius", &gwhat)?;
                let l = self.positive(shape, "length", &gwhat)?;
                let ring = circumscribed(r);
                let pts = [-0.5 * l, 0.5 * l]
                    .iter()
                    .flat_map(|&z| ring.iter().map(move |p| Vector3::new(p[0], p[1], z)))
                    .collect();
                polygons.push((pts, true));
            }
            "sphere" => {
                let r = self.positive(shape, "radius", &gwhat)?;
                let mut pts: Vec<Vector3<f64>> = circumscribed(r)
                    .iter()
                    .map(|p| Vector3::new(p[0], p[1], 0.0))
                    .collect();
                pts.push(Vector3::new(0.0, 0.0, -r));
                pts.push(Vector3::new(0.0, 0.0, r));
                polygons.push((pts, true));
            }
            "box" => {
                let node = child(shape, "size")
                    .ok_or_else(|| self.err(shape, &gwhat, "missing <size>"))?;
                let s = self.numbers(node, &format!("{gwhat} <size>"), 3)?;
                if s.iter().any(|&v| v <= 0.0) {
                    return Err(self.err(
                        node,
                        &format!("{gwhat} <size>"),
                        format!("every size must be > 0 (m), got {s:?}"),
                    ));
                }
                let mut pts = Vec::with_capacity(8);
                for sx in [-0.5, 0.5] {
                    for sy in [-0.5, 0.5] {
                        for sz in [-0.5, 0.5] {
                            pts.push(Vector3::new(sx * s[0], sy * s[1], sz * s[2]));
                        }
                    }
                }
                polygons.push((pts, true));
            }
            "polyline" => {
                let h = self.positive(shape, "height", &gwhat)?;
                let mut ring = Vec::new();
                for p in shape.children().filter(|n| n.has_tag_name("point")) {
                    let v = self.numbers(p, &format!("{gwhat} <point>"), 2)?;
                    ring.push([v[0], v[1]]);
                }
                if ring.len() > 1 && ring.first() == ring.last() {
                    ring.pop();
                }
                if ring.len() < 3 {
                    return Err(self.err(
                        shape,
                        &gwhat,
                        format!("needs at least 3 points, got {}", ring.len()),
                    ));
                }
                let upright = (pose.r[(2, 2)] - 1.0).abs() < 1e-9;
                let pts = [0.0, h]
                    .iter()
                    .flat_map(|&z| ring.iter().map(move |p| Vector3::new(p[0], p[1], z)))
                    .collect::<Vec<_>>();
                if upright {
                    let z: Vec<f64> = pts.iter().map(|p| pose.apply(*p).z).collect();
                    if !self.in_band(&z, name, tag) {
                        return Ok(());
                    }
                    let polygon = ring
                        .iter()
                        .map(|p| {
                            let w = pose.apply(Vector3::new(p[0], p[1], 0.0));
                            [w.x, w.y]
                        })
                        .collect();
                    self.out.obstacles.push(ImportedObstacle {
                        name: name.to_string(),
                        polygon,
                    });
                    return Ok(());
                }
                polygons.push((pts, true));
            }
            "plane" => {
                self.out
                    .skipped
                    .push(format!("{}: plane (the ground)", self.at(shape, what)));
                return Ok(());
            }
            other => {
                self.out.skipped.push(format!(
                    "{}: <{other}> geometry is not supported (use boxes, cylinders or polylines)",
                    self.at(shape, what)
                ));
                return Ok(());
            }
        }
        for (pts, _) in polygons {
            let world: Vec<Vector3<f64>> = pts.iter().map(|p| pose.apply(*p)).collect();
            let z: Vec<f64> = world.iter().map(|p| p.z).collect();
            if !self.in_band(&z, name, tag) {
                continue;
            }
            let flat: Vec<[f64; 2]> = world.iter().map(|p| [p.x, p.y]).collect();
            let hull = convex_hull(&flat);
            if hull.len() < 3 {
                self.out.skipped.push(format!(
                    "{name}: <{tag}> stands on edge (no area on the ground)"
                ));
                continue;
            }
            self.out.obstacles.push(ImportedObstacle {
                name: name.to_string(),
                polygon: hull,
            });
        }
        Ok(())
    }

    fn in_band(&mut self, z: &[f64], name: &str, tag: &str) -> bool {
        let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi < MIN_OBSTACLE_TOP {
            self.out.skipped.push(format!(
                "{name}: <{tag}> lies on the ground (top at {hi:.3} m)"
            ));
            false
        } else if lo > MAX_OBSTACLE_BOTTOM {
            self.out.skipped.push(format!(
                "{name}: <{tag}> is above the robot (bottom at {lo:.3} m)"
            ));
            false
        } else {
            true
        }
    }
}

fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    node.children().find(|n| n.has_tag_name(tag))
}

/// The regular polygon circumscribing a circle of radius `r` (m): at least 8 sides, enough
/// that its corners stick out by at most 1 cm, at most 32.
fn circumscribed(r: f64) -> Vec<[f64; 2]> {
    let mut n = 8usize;
    while n < 32 && r * (1.0 / (std::f64::consts::PI / n as f64).cos() - 1.0) > 0.01 {
        n += 1;
    }
    let rc = r / (std::f64::consts::PI / n as f64).cos();
    (0..n)
        .map(|i| {
            let t = std::f64::consts::TAU * (i as f64 + 0.5) / n as f64;
            [rc * t.cos(), rc * t.sin()]
        })
        .collect()
}

/// Reads a Gazebo world file (SDF): the footprint of every model's collision geometry.
///
/// # Errors
/// [`ImportError::Io`] if the file cannot be read; [`ImportError::Invalid`] naming the line
/// and the element for XML that does not parse, a file without `<world>`, and poses, sizes
/// or points that are not numbers or out of range.
pub fn read_gazebo(path: &Path) -> Result<GazeboWorld, ImportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let doc = Document::parse(&text).map_err(|e| {
        let p = e.pos();
        ImportError::invalid(
            path,
            format!("line {}, column {}", p.row, p.col),
            format!("not XML: {e}"),
        )
    })?;
    let root = doc.root_element();
    let world = if root.has_tag_name("world") {
        root
    } else {
        child(root, "world").ok_or_else(|| {
            ImportError::invalid(
                path,
                "<sdf>",
                "no <world> element (is this a Gazebo world file?)",
            )
        })?
    };
    let mut reader = Reader {
        file: path,
        doc: &doc,
        out: GazeboWorld::default(),
    };
    // Poses of a saved simulation state replace those of the models.
    let mut state: Vec<(String, Pose)> = Vec::new();
    if let Some(s) = child(world, "state") {
        for m in s.children().filter(|n| n.has_tag_name("model")) {
            let name = m.attribute("name").unwrap_or("").to_string();
            let pose = reader.pose_of(m, &format!("<state> model '{name}'"))?;
            state.push((name, pose));
        }
    }
    for model in world.children().filter(|n| n.has_tag_name("model")) {
        reader.model(model, &Pose::identity(), &state)?;
    }
    for include in world.children().filter(|n| n.has_tag_name("include")) {
        let at = reader.at(include, "<include>");
        reader.out.skipped.push(format!(
            "{at}: <include> not resolved (its model file is not read)"
        ));
    }
    Ok(reader.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads `body` as the world of an SDF file written to a directory of its own (one per
    /// call: the tests run in parallel), removed afterwards.
    fn world(body: &str) -> Result<GazeboWorld, ImportError> {
        static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let d = std::env::temp_dir().join(format!("slap-sdf-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("test.world");
        std::fs::write(
            &f,
            format!("<sdf version='1.6'><world name='default'>{body}</world></sdf>"),
        )
        .unwrap();
        let read = read_gazebo(&f);
        let _ = std::fs::remove_dir_all(&d);
        read
    }

    #[test]
    fn cylinder_box_polyline_with_poses() {
        let w = world(
            "<model name='ground_plane'><static>1</static><link name='link'><collision name='c'><geometry><plane><normal>0 0 1</normal></plane></geometry></collision></link></model>
             <model name='cyl'><static>1</static><pose frame=''>1 2 0 0 0 0</pose><link name='link'><collision name='c'><geometry><cylinder><radius>0.075</radius><length>0.8</length></cylinder></geometry></collision></link></model>
             <model name='box'><pose>0 0 0.5 0 0 1.5707963267948966</pose><link name='l'><pose>1 0 0 0 0 0</pose><collision name='c'><geometry><box><size>2 1 1</size></box></geometry></collision></link></model>
             <model name='wall'><link name='l'><collision name='c'><geometry><polyline><point>0 0</point><point>2 0</point><point>2 1</point><point>1 1</point><point>1 2</point><point>0 2</point><height>1</height></polyline></geometry></collision></link></model>
             <model name='lamp'><pose>0 0 3 0 0 0</pose><link name='l'><collision name='c'><geometry><sphere><radius>0.2</radius></sphere></geometry></collision></link></model>",
        )
        .unwrap();
        assert_eq!(w.models, 5);
        assert_eq!(w.obstacles.len(), 3, "{:?}", w.skipped);
        assert_eq!(w.skipped.len(), 2);
        let cyl = &w.obstacles[0];
        assert_eq!(cyl.polygon.len(), 8);
        for p in &cyl.polygon {
            let d = (p[0] - 1.0).hypot(p[1] - 2.0);
            assert!((0.075..0.075 * 1.09).contains(&d));
        }
        // The box: link offset 1 along the model's x, turned by 90°: centre (0, 1), 1 × 2.
        let b = &w.obstacles[1].polygon;
        let (xs, ys): (Vec<f64>, Vec<f64>) = b.iter().map(|p| (p[0], p[1])).unzip();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        assert!((span(&xs) - 1.0).abs() < 1e-9 && (span(&ys) - 2.0).abs() < 1e-9);
        assert_eq!(w.obstacles[2].polygon.len(), 6, "the L as written");
    }

    #[test]
    fn errors_name_the_line_and_element() {
        let e = world("<model name='m'>\n<pose>1 2 x 0 0 0</pose></model>")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("model 'm' <pose>"),
            "{e}"
        );
        let e = world("<model name='m'><link name='l'><collision name='c'><geometry><box><size>1 0 1</size></box></geometry></collision></link></model>")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("<box> <size>") && e.contains("must be > 0"),
            "{e}"
        );
        let e = world("<model name='m'>").unwrap_err().to_string();
        assert!(e.contains("not XML"), "{e}");
    }
}
