//! The integration tests, one binary: every file here is a module (`cargo test
//! --test integration MODULE::` runs one of them). One binary instead of one per file
//! links the crate once and lets the test harness spread every test over the cores.

mod common;

mod belief_filter;
mod bench_cli;
mod cli;
mod closed_loop;
mod compare;
mod controller;
mod convex_oracle;
mod day_one;
mod defaults;
mod dynamic;
mod ekf;
mod faults;
mod fuzz;
mod generate;
mod geometry_covers;
mod geometry_props;
mod geometry_vectors;
mod guards;
mod homotopy_explore;
mod homotopy_resample;
mod html_browser;
mod import;
mod layers;
mod margin;
mod mc;
mod mcap_log;
mod newton;
mod obstacles;
mod public_items;
mod robustness;
mod scenario_errors;
mod serve;
mod spec;
mod vectors;
