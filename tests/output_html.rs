//! The HTML viewer in a real browser: headless Chromium loads the page with
//! no console errors, the page reports every curve rendered, and a
//! screenshot shows the curves (curve-coloured pixels above a threshold).
//! Skips with a message when chromium (or, for the pixel count, Python with
//! Pillow) is missing.

mod common;

use std::path::Path;
use std::process::Command;

use common::*;
use glam::DVec3;
use xsect::output::{OutputFormat, OutputOptions};

fn chromium() -> Option<String> {
    let candidates = [
        std::env::var("XSECT_CHROMIUM").unwrap_or_default(),
        "chromium".into(),
        "chromium-browser".into(),
        "google-chrome".into(),
    ];
    candidates.into_iter().filter(|c| !c.is_empty()).find(|c| {
        Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn run_chromium(bin: &str, profile: &Path, extra: &[String], page: &Path) -> (String, String) {
    let mut cmd = Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-quic",
        "--enable-logging=stderr",
        "--v=0",
        "--window-size=1000,700",
        "--virtual-time-budget=3000",
    ]);
    cmd.arg(format!("--user-data-dir={}", profile.display()));
    cmd.args(extra);
    cmd.arg(format!("file://{}", page.display()));
    let out = cmd.output().expect("run chromium");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Console messages Chromium logged at error level, or uncaught exceptions.
fn console_errors(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .filter(|l| {
            l.contains("CONSOLE")
                && (l.contains("Uncaught") || l.contains("Error") || l.contains(":ERROR:"))
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn chromium_renders_every_curve_without_console_errors() {
    let Some(bin) = chromium() else {
        eprintln!("SKIP HTML browser check: no chromium (apt-get install chromium, or set XSECT_CHROMIUM)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scene = plate_scene(12, DVec3::new(352_000.0, 5_621_000.0, 40.0));
    let page = write_all(
        OutputFormat::Html,
        dir.path(),
        &OutputOptions::default(),
        &scene,
    );
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "no network references"
    );
    let loops: usize = scene.iter().map(|(r, _)| r.loops.len()).sum();

    let (dom, stderr) = run_chromium(
        &bin,
        &dir.path().join("profile1"),
        &["--dump-dom".into()],
        &page,
    );
    let errors = console_errors(&stderr);
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    assert!(
        !dom.contains("data-xsect-error=\""),
        "page reported an error: {dom:.2000}"
    );
    assert!(
        dom.contains(&format!("data-xsect=\"rendered {loops} curves\"")),
        "page did not report {loops} curves rendered; stderr:\n{stderr}"
    );
    assert!(dom.contains("12 slices, 60 curves (48 holes)"));

    // interaction, driven by the page's own self-test (synthetic events)
    let mut url = page.clone().into_os_string();
    url.push("#selftest");
    let (dom_t, stderr_t) = run_chromium(
        &bin,
        &dir.path().join("profile4"),
        &["--dump-dom".into()],
        Path::new(&url),
    );
    assert!(console_errors(&stderr_t).is_empty(), "{stderr_t}");
    let st = dom_t
        .split("data-selftest=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap_or_else(|| panic!("no self-test result: {stderr_t}"));
    eprintln!("self-test: {st}");
    assert!(
        st.contains("hover=6;tip=slice 6  t in [50, 51.66667) mm  5 loop(s)"),
        "{st}"
    );
    assert!(
        st.contains("rotated=true") && st.contains("zoomed=true"),
        "{st}"
    );
    assert!(st.contains("points=6:640"), "{st}");

    // negative control: the detectors do catch a failing page
    let broken = dir.path().join("broken.html");
    std::fs::write(
        &broken,
        html.replacen(
            "<script>XS.push(",
            "<script>undefinedFunction();XS.push(",
            1,
        ),
    )
    .unwrap();
    let (dom_b, stderr_b) = run_chromium(
        &bin,
        &dir.path().join("profile3"),
        &["--dump-dom".into()],
        &broken,
    );
    assert!(
        !console_errors(&stderr_b).is_empty() || dom_b.contains("data-xsect-error=\""),
        "a page with an uncaught error went unnoticed"
    );

    let shot = dir.path().join("shot.png");
    let (_, stderr) = run_chromium(
        &bin,
        &dir.path().join("profile2"),
        &[format!("--screenshot={}", shot.display())],
        &page,
    );
    assert!(shot.exists(), "no screenshot: {stderr}");
    if let Ok(keep) = std::env::var("XSECT_KEEP") {
        let _ = std::fs::copy(&shot, Path::new(&keep).join("viewer.png"));
        let _ = std::fs::copy(&page, Path::new(&keep).join("viewer.html"));
    }
    if let Err(why) = python_has(&["PIL"]) {
        eprintln!("SKIP pixel count of the screenshot: {why}");
        return;
    }
    let code = r#"
import sys
from PIL import Image
im = Image.open(sys.argv[1]).convert("RGB")
red = blue = 0
for r, g, b in im.getdata():
    if r > 150 and g < 110 and b < 110: red += 1
    if b > 120 and r < 90 and g > 80 and g < 160: blue += 1
print(red, blue, im.size[0] * im.size[1])
"#;
    let out = Command::new(python())
        .args(["-c", code])
        .arg(&shot)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<u64> = text
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    assert_eq!(
        v.len(),
        3,
        "{text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "screenshot: {} red (outer) and {} blue (hole) pixels of {}",
        v[0], v[1], v[2]
    );
    assert!(v[0] > 2000, "too few outer-loop pixels: {}", v[0]);
    assert!(v[1] > 1000, "too few hole pixels: {}", v[1]);
}
