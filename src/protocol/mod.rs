//! The controller behind a line protocol (`slap serve`, `docs/protocol.md`): any robot stack
//! — a ROS 2 node in Python, a C++ process, a notebook — drives a [`Controller`] over one
//! JSON object per line on stdin/stdout.
//!
//! ```text
//! ← {"hello": {"protocol": "slap-jsonl", "version": 1, "scenario": {…}}}
//! → {"id": 1, "op": "reset", "seed": 7}
//! ← {"id": 1, "result": {"seed": 7, "status": {"kind": "running"}, …}}
//! → {"id": 2, "op": "act", "t": 0.0}
//! ← {"id": 2, "result": {"control": [0.41, 0.36], "plan": {…}, …}}
//! → {"id": 3, "op": "observe", "control": [0.41, 0.36], "z": [2.1, 0.05, 1.9, -0.7]}
//! ← {"id": 3, "result": {"estimate": […], "goal_probability": 0.0, …}}
//! ```
//!
//! [`Session`] maps one request line to one response line, so the protocol is tested here
//! without a process; the binary only reads lines and writes the answers. [`wire`] is the
//! one place where what a client sends becomes the controller's inputs (the Python package
//! uses it too). This module uses the controller and the scenario, never the simulation.
//!
//! [`Controller`]: crate::controller::Controller

mod session;
pub mod wire;

pub use session::Session;
pub use wire::{ErrorCode, WireError};

/// The protocol's name, in the `hello` line.
pub const PROTOCOL: &str = "slap-jsonl";

/// The protocol version, in the `hello` line. It changes when a request or a reply loses
/// or changes a field; new optional fields and new requests keep it.
pub const PROTOCOL_VERSION: u32 = 1;

/// The requests of this protocol version.
pub const REQUESTS: &[&str] = &[
    "hello",
    "reset",
    "act",
    "observe",
    "observe_obstacles",
    "belief",
    "status",
];

/// The longest request line served (bytes, without the newline); a longer one is answered
/// with a `too_large` error and skipped.
pub const MAX_REQUEST_BYTES: usize = 1 << 20;

/// The response to a line longer than [`MAX_REQUEST_BYTES`].
pub fn too_large_line(bytes: usize) -> String {
    session::error_line(
        None,
        &WireError {
            code: ErrorCode::TooLarge,
            key: None,
            message: format!(
                "the request line has more than {MAX_REQUEST_BYTES} bytes ({bytes} read); \
                 it was skipped"
            ),
        },
    )
}
