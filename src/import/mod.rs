//! Maps in: Gazebo worlds (SDF) and ROS `map_server` occupancy grids (YAML + PGM/PNG), as
//! obstacle polygons for a scenario (`docs/scenario-format.md`, `[world]`;
//! `docs/geometry.md`, "Maps").
//!
//! - [`read_gazebo`]: every model's collision geometry (cylinders, boxes, polylines) at its
//!   pose, projected on the ground plane, as convex polygons (polylines as written);
//! - [`read_map`]: a `map_server` YAML file and its image, thresholded into occupied cells
//!   (unknown cells as occupied or free, [`UnknownCells`]); [`map_obstacles`] turns the cells
//!   into convex pieces ([`crate::geometry::OccupancyGrid::obstacles`]);
//! - [`write_scenario`]: a complete scenario file around imported obstacles (`slap import`).
//!
//! Every problem with a file is an [`ImportError`] naming the file, the key or line, and
//! what is wrong.

mod gazebo;
mod map;
mod writer;

pub use gazebo::{read_gazebo, GazeboWorld, ImportedObstacle};
pub use map::{map_obstacles, read_map, MapFile, UnknownCells, MAX_MAP_CELLS};
pub use writer::{
    import_scenario, write_scenario, ImportOptions, ImportReport, ImportSource,
    DEFAULT_BODY_RADIUS, IMPORT_DT,
};

use std::path::PathBuf;

/// A map or world file that cannot be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is malformed or inconsistent; `at` names the key, line or element.
    #[error("{}: {at}: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Where: `line 3`, `` `resolution` ``, `model 'box_2' <box><size>`, `header`, …
        at: String,
        /// What is wrong.
        message: String,
    },
}

impl ImportError {
    pub(crate) fn invalid(
        file: &std::path::Path,
        at: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            file: file.to_path_buf(),
            at: at.into(),
            message: message.into(),
        }
    }
}
