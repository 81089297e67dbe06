//! `run.html` in a real browser: headless Chromium loads the page written by
//! `slap run --html` for a short convex run, at two frames (`?frame=N`), and the dumped DOM
//! shows that the script ran without errors, drew the requested frame, and that different
//! frames give different canvas pixels (the page writes an FNV-1a hash of them) while the
//! same frame gives the same pixels.
//!
//! Skips with a notice when no Chromium is installed, unless `SLAP_REQUIRE_BROWSER` is set
//! (as in `.ci/run`), in which case a missing browser fails the test.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common;
use common::temp_dir;

const CONVEX: &str = include_str!("../../scenarios/convex.toml");

/// `$SLAP_CHROMIUM`, else the first of the usual names found on `PATH`.
fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SLAP_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ]
    .iter()
    .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
    .find(|p| p.is_file())
}

/// Loads `page?frame=N` headless and returns the serialised DOM after the script ran.
fn dump_dom(chromium: &Path, page: &Path, frame: usize) -> String {
    let profile = temp_dir("profile");
    let url = format!("file://{}?frame={frame}", page.display());
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(["--virtual-time-budget=3000", "--dump-dom", &url])
        .output()
        .expect("chromium starts");
    let _ = std::fs::remove_dir_all(&profile);
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of `name="…"` on the `<body>` tag of `dom`.
fn body_attr(dom: &str, name: &str) -> String {
    let start = dom.find("<body").expect("a <body> tag");
    let tag = &dom[start..start + dom[start..].find('>').expect("end of <body>")];
    let key = format!("{name}=\"");
    let at = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} on {tag}"))
        + key.len();
    tag[at..at + tag[at..].find('"').unwrap()].to_string()
}

fn element_text<'a>(dom: &'a str, id: &str) -> &'a str {
    let open = format!("id=\"{id}\"");
    let at = dom.find(&open).unwrap_or_else(|| panic!("no #{id}"));
    let from = at + dom[at..].find('>').unwrap() + 1;
    &dom[from..from + dom[from..].find("</").unwrap()]
}

#[test]
fn run_html_plays_in_headless_chromium() {
    let Some(chromium) = find_chromium() else {
        assert!(
            std::env::var_os("SLAP_REQUIRE_BROWSER").is_none(),
            "SLAP_REQUIRE_BROWSER is set but no chromium was found on PATH"
        );
        // Written to the process's stderr, not through `eprintln!`, which the test harness
        // captures and shows only for failures: the skip must be visible in `cargo test`.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "NOTICE: no chromium found; skipping the browser test of run.html \
             (set SLAP_REQUIRE_BROWSER=1 to make this a failure)"
        );
        return;
    };
    // A short run. Scenario names are labels (no `/`), so the hostile `</script>` is put
    // into the record's name directly: the page must survive any string in a record.
    let dir = temp_dir("run");
    let scenario = CONVEX.replacen("max_steps = 300", "max_steps = 25", 1);
    let file = dir.join("short.toml");
    std::fs::write(&file, scenario).unwrap();
    let scenario = slap::scenario::load(&file).unwrap();
    let mut run = slap::sim::run(&scenario, 1).unwrap();
    run.scenario = "convex </script><script>document.title='injected'</script>".into();
    let options = slap::output::html::HtmlOptions {
        threshold: Some(scenario.goal.probability),
    };
    slap::output::html::write_run_html(&run, &options, &dir.join("run.html")).unwrap();
    let page = dir.join("run.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert_eq!(
        html.matches("</script>").count(),
        3,
        "only the page's own closing tags"
    );

    let first = dump_dom(&chromium, &page, 0);
    let later = dump_dom(&chromium, &page, 20);
    let again = dump_dom(&chromium, &page, 20);
    for (dom, frame) in [(&first, "0"), (&later, "20"), (&again, "20")] {
        assert_eq!(
            body_attr(dom, "data-errors"),
            "0",
            "script errors: {}",
            element_text(dom, "errors")
        );
        assert_eq!(body_attr(dom, "data-ready"), "1");
        assert_eq!(body_attr(dom, "data-frame"), frame);
        assert_eq!(body_attr(dom, "data-drawn"), "1", "drawn once, paused");
        assert_eq!(body_attr(dom, "data-hash").len(), 8);
        assert!(dom.contains("<title>slap: convex &lt;/script&gt;"));
        assert!(element_text(dom, "title").contains("convex &lt;/script&gt;&lt;script&gt;"));
    }
    let readout = element_text(&later, "readout");
    assert!(
        readout.starts_with("t = 2.00 s (step 20 of 25)"),
        "{readout}"
    );
    assert!(readout.contains("plan: "), "{readout}");
    assert_ne!(
        body_attr(&first, "data-hash"),
        body_attr(&later, "data-hash"),
        "frames 0 and 20 drew the same pixels"
    );
    assert_eq!(
        body_attr(&later, "data-hash"),
        body_attr(&again, "data-hash"),
        "the same frame drew different pixels"
    );
    // The error hook works: a page whose data does not parse reports it.
    let broken = dir.join("broken.html");
    std::fs::write(
        &broken,
        html.replacen("{\"scenario\"", "{\"scenario\"::", 1),
    )
    .unwrap();
    let dom = dump_dom(&chromium, &broken, 0);
    assert_eq!(body_attr(&dom, "data-errors"), "1");
    assert!(element_text(&dom, "errors").contains("JSON"), "{dom}");
    let _ = std::fs::remove_dir_all(&dir);
}
