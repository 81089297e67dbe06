//! `slap serve SCENARIO`: the line protocol of `docs/protocol.md` on stdin/stdout. The
//! requests are answered by [`slap::protocol::Session`]; this loop only frames lines.

use slap::protocol::{too_large_line, Session, MAX_REQUEST_BYTES};
use slap::{scenario, Error};
use std::io::{BufRead, Read, Write};
use std::path::Path;

/// Serves `file`'s controller until stdin closes: the `hello` line first, then one response
/// line per request line (blank lines are skipped). A request that makes the controller
/// panic is answered with an error and the controller is dropped (the client sends `reset`).
///
/// # Errors
/// The scenario's errors (before the `hello` line); a failure to read stdin or to write
/// stdout.
pub fn serve_command(file: &Path) -> Result<(), Error> {
    let sc = scenario::load(file)?;
    let io_err = |source| Error::Io {
        path: "<stdio>".into(),
        source,
    };
    let mut session = Session::new(sc);
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut output = std::io::stdout().lock();
    let mut send = |line: &str| -> Result<(), Error> {
        output
            .write_all(line.as_bytes())
            .and_then(|()| output.write_all(b"\n"))
            .and_then(|()| output.flush())
            .map_err(io_err)
    };
    send(&session.hello())?;
    let mut buf = Vec::new();
    loop {
        buf.clear();
        let read = Read::by_ref(&mut input)
            .take(MAX_REQUEST_BYTES as u64 + 1)
            .read_until(b'\n', &mut buf)
            .map_err(io_err)?;
        if read == 0 {
            return Ok(());
        }
        if buf.len() > MAX_REQUEST_BYTES && buf.last() != Some(&b'\n') {
            // Skip the rest of the over-long line.
            let mut skipped = buf.len();
            loop {
                let chunk = input.fill_buf().map_err(io_err)?;
                if chunk.is_empty() {
                    break;
                }
                match chunk.iter().position(|&b| b == b'\n') {
                    Some(i) => {
                        input.consume(i + 1);
                        skipped += i;
                        break;
                    }
                    None => {
                        let n = chunk.len();
                        input.consume(n);
                        skipped += n;
                    }
                }
            }
            send(&too_large_line(skipped))?;
            continue;
        }
        if buf.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let reply =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| session.handle_bytes(&buf)));
        match reply {
            Ok(line) => send(&line)?,
            Err(_) => {
                session.forget_controller();
                send(
                    r#"{"error":{"code":"failed","message":"internal error while serving the request (reported on stderr); the controller was dropped: send `reset`"}}"#,
                )?;
            }
        }
    }
}
