//! Map import end to end: the shipped ROS maps and their scenarios, a BARN world through the
//! Gazebo importer, and a 0.05 m costmap of that world through the map importer without
//! raising any limit (issue: real maps at scale).

use std::path::{Path, PathBuf};

use slap::geometry::OccupancyGrid;
use slap::import::{read_gazebo, read_map, UnknownCells};
use slap::scenario;
use slap::scenario::{import_scenario, ImportOptions, ImportSource};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn temp(tag: &str) -> crate::common::TempDir {
    crate::common::temp_dir(&format!("import-{tag}"))
}

#[test]
fn shipped_map_scenarios_load_with_start_and_goal_in_free_space() {
    for (name, pieces_at_least) in [("tb3_sandbox", 20), ("depot", 100)] {
        let sc = scenario::load(&repo(&format!("maps/{name}.toml"))).unwrap();
        assert!(
            sc.world.obstacles.len() >= pieces_at_least,
            "{name}: {}",
            sc.world.obstacles.len()
        );
        assert_eq!(sc.ellipse_owner.len(), sc.homotopy_ellipses.len());
        // Every occupied cell lies in some obstacle piece (the simplification only grows).
        let m = read_map(&repo(&format!("maps/{name}.yaml")), UnknownCells::Occupied).unwrap();
        let g = &m.grid;
        for row in (0..g.height).step_by(3) {
            for col in (0..g.width).step_by(3) {
                if g.occupied[row * g.width + col] {
                    let c = g.to_world(col as f64 + 0.5, row as f64 + 0.5);
                    assert!(
                        sc.world.obstacles.iter().any(|o| o.polygon.contains(c)),
                        "{name}: occupied cell ({row}, {col}) at {c:?} not covered"
                    );
                }
            }
        }
    }
}

#[test]
fn a_start_in_a_wall_and_a_goal_off_the_map_are_refused() {
    let d = temp("refuse");
    let opts = |start: [f64; 2], goal: [f64; 2]| ImportOptions {
        source: ImportSource::Map(repo("maps/tb3_sandbox.yaml")),
        start,
        goal,
        landmarks: vec![],
        body_radius: 0.15,
        goal_radius: None,
        unknown: UnknownCells::Occupied,
        name: None,
    };
    let out = d.join("s.toml");
    let e = import_scenario(&opts([0.0, 0.0], [1.75, 0.5]), &out)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("robot.start") && e.contains("occupied cells"),
        "{e}"
    );
    let e = import_scenario(&opts([-1.75, -0.5], [50.0, 0.5]), &out)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("goal.state") && e.contains("outside the map"),
        "{e}"
    );
}

#[test]
fn a_barn_world_imports_from_gazebo_and_as_a_fine_costmap() {
    let world = repo("tests/data/barn/world_0.world");
    let w = read_gazebo(&world).unwrap();
    assert_eq!(w.obstacles.len(), 209);
    assert_eq!(w.skipped.len(), 1, "the ground plane: {:?}", w.skipped);
    let d = temp("barn");
    let opts = ImportOptions {
        source: ImportSource::Gazebo(world.clone()),
        start: [-2.25, 3.0],
        goal: [-2.25, 13.0],
        landmarks: vec![[0.5, 3.0], [0.5, 13.0]],
        body_radius: 0.25,
        goal_radius: Some(1.0),
        unknown: UnknownCells::Occupied,
        name: None,
    };
    let (spec, report) = import_scenario(&opts, &d.join("barn.toml")).unwrap();
    assert_eq!(report.obstacles, 209);
    assert_eq!(spec.obstacles.len(), 209);
    // The barrier of a map: the shipped scenarios' weights and a finite reach (the spatial
    // index culls), written into the file.
    let b = spec.planner.barrier.as_ref().expect("[planner.barrier]");
    assert_eq!(b.m, Some(scenario::IMPORT_BARRIER_M));
    assert_eq!(b.axis_weight, Some(scenario::IMPORT_AXIS_WEIGHT));
    assert_eq!(b.reach, Some(scenario::IMPORT_REACH));

    // Rasterise the cylinders at 0.05 m (a cell is occupied when its centre lies within half
    // a cell of a footprint, as a costmap marks cells a cylinder touches) over the field and
    // the approach, and import that costmap.
    let (res, origin) = (0.05, [-5.0, 0.0]);
    let (width, height) = (120usize, 300usize);
    let mut occupied = vec![false; width * height];
    let polygons: Vec<slap::geometry::Polygon> = w
        .obstacles
        .iter()
        .map(|o| slap::geometry::Polygon::new(&o.name, o.polygon.clone()).unwrap())
        .collect();
    for row in 0..height {
        for col in 0..width {
            let c = [
                origin[0] + (col as f64 + 0.5) * res,
                origin[1] + (row as f64 + 0.5) * res,
            ];
            occupied[row * width + col] = polygons.iter().any(|p| p.distance_to(c) < 0.5 * res);
        }
    }
    let cells = occupied.iter().filter(|&&o| o).count();
    assert!(cells > 9 * 209, "{cells} occupied cells");
    let grid = OccupancyGrid {
        width,
        height,
        resolution: res,
        origin,
        yaw: 0.0,
        occupied,
    };
    let mut pgm = format!("P5\n{width} {height}\n255\n").into_bytes();
    for row in (0..height).rev() {
        for col in 0..width {
            pgm.push(if grid.occupied[row * width + col] {
                0
            } else {
                254
            });
        }
    }
    std::fs::write(d.join("barn.pgm"), pgm).unwrap();
    std::fs::write(
        d.join("barn.yaml"),
        "image: barn.pgm\nresolution: 0.05\norigin: [-5.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    let opts = ImportOptions {
        source: ImportSource::Map(d.join("barn.yaml")),
        ..opts
    };
    let (_, report) = import_scenario(&opts, &d.join("costmap.toml")).unwrap();
    assert!(report.obstacles > 0 && report.obstacles <= scenario::MAX_MAP_OBSTACLES);
    println!(
        "BARN world 0 at 0.05 m: {cells} occupied cells -> {} convex obstacles, {} ellipses",
        report.obstacles, report.ellipses
    );
}

#[test]
fn a_missing_or_broken_map_names_the_file_and_line() {
    let d = temp("broken");
    let base = std::fs::read_to_string(repo("maps/tb3_sandbox.toml")).unwrap();
    let text = base.replace("map = \"tb3_sandbox.yaml\"", "map = \"nope.yaml\"");
    let e = scenario::from_toml(&text, &d.join("s.toml")).unwrap_err();
    assert!(
        matches!(e, slap::Error::Import(slap::import::ImportError::Io { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("nope.yaml"), "{e}");
    std::fs::write(
        d.join("bad.yaml"),
        "image: x.pgm\nresolution: fine\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    let text = base.replace("map = \"tb3_sandbox.yaml\"", "map = \"bad.yaml\"");
    let e = scenario::from_toml(&text, &d.join("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.yaml") && e.contains("line 2: `resolution`"),
        "{e}"
    );
}
