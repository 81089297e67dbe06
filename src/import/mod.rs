//! Maps in: Gazebo worlds (SDF) and ROS `map_server` occupancy grids (YAML + PGM/PNG), as
//! obstacle polygons for a scenario (`docs/scenario-format.md`, `[world]`;
//! `docs/geometry.md`, "Maps").
//!
//! - [`read_gazebo`]: every model's collision geometry (cylinders, boxes, polylines) at its
//!   pose, projected on the ground plane, as convex polygons (polylines as written);
//! - [`read_map`]: a `map_server` YAML file and its image, thresholded into occupied cells
//!   (unknown cells as occupied or free, [`UnknownCells`]); [`map_obstacles`] turns the cells
//!   into convex pieces ([`crate::geometry::OccupancyGrid::obstacles`]);
//! - [`write_scenario`](crate::scenario::write_scenario): a complete scenario file around imported obstacles (`slap import`).
//!
//! Every problem with a file is an [`ImportError`] naming the file, the key or line, and
//! what is wrong.

mod gazebo;
mod map;

pub use gazebo::{read_gazebo, GazeboWorld, ImportedObstacle};
pub use map::{map_obstacles, read_map, MapFile, UnknownCells, MAX_MAP_CELLS};

pub use crate::error::ImportError;
