//! The HTML and the SVG animations play in a real browser: headless Chromium loads each from file://,
//! the HTML player's script runs without an error and has advanced frames, and screenshots at two
//! virtual times are not blank (the robot's blue is on them) and differ.
//!
//! Virtual time (`--virtual-time-budget`) makes each run deterministic: the page's clock, timers and
//! SVG animation advance by exactly the budget, however loaded the machine is. Every browser run is
//! killed, with its process group, after 60 s of wall-clock time, and the test then fails saying so.
//!
//! Without `chromium` on PATH the tests say loudly that they are skipped, unless
//! `TIPTOE_REQUIRE_BROWSER=1` (set by `.ci/run`), in which case they fail.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a browser run may take (wall-clock).
const TIMEOUT: Duration = Duration::from_secs(60);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tiptoe-browser-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Chromium on PATH, or `None` after saying that the test is skipped (a failure when
/// `TIPTOE_REQUIRE_BROWSER=1`).
fn chromium(test: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found = std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file());
    if found.is_none() {
        assert!(
            std::env::var("TIPTOE_REQUIRE_BROWSER").as_deref() != Ok("1"),
            "{test}: chromium not found on PATH, and TIPTOE_REQUIRE_BROWSER=1 requires it"
        );
        // straight to the process's stderr: the test harness hides what a passing test prints
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "\n*** {test}: skipped: chromium not found on PATH (install it, or set \
             TIPTOE_REQUIRE_BROWSER=1 to make this a failure) ***\n"
        );
    }
    found
}

/// What one headless run printed.
struct Run {
    stdout: String,
    stderr: String,
}

/// Runs headless Chromium on `url` with `args` and `budget_ms` of virtual time, in its own process
/// group and profile folder; kills the group after [`TIMEOUT`] and fails.
fn headless(browser: &Path, work: &Path, budget_ms: u32, args: &[String], url: &str) -> Run {
    let profile = work.join(format!("profile-{budget_ms}-{}", args.len()));
    let (out, err) = (work.join("chromium.out"), work.join("chromium.err"));
    let mut cmd = Command::new(browser);
    cmd.args([
        "--headless=new",
        "--no-sandbox", // the tests may run as root, where Chromium refuses its sandbox
        "--disable-gpu",
        "--no-first-run",
        "--no-default-browser-check",
        "--disable-extensions",
        "--disable-background-networking",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .arg(format!("--virtual-time-budget={budget_ms}"))
    .args(args)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(std::fs::File::create(&out).unwrap())
    .stderr(std::fs::File::create(&err).unwrap());
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    let mut child = cmd.spawn().expect("start chromium");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > TIMEOUT {
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    // the whole group: the browser's renderer and helper processes too, finished or not
    #[cfg(unix)]
    unsafe {
        libc::kill(-(child.id() as libc::pid_t), libc::SIGKILL);
    }
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&profile);
    let run = Run {
        stdout: std::fs::read_to_string(&out).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
    };
    let Some(status) = status else {
        panic!(
            "chromium on {url} did not finish within {} s and was killed; its stderr:\n{}",
            TIMEOUT.as_secs(),
            run.stderr
        );
    };
    assert!(
        status.success(),
        "chromium on {url}: {status}; its stderr:\n{}",
        run.stderr
    );
    run
}

/// The page's console messages and uncaught errors, as Chromium logs them with --enable-logging.
fn console_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .collect()
}

/// A screenshot, decoded to 8-bit RGBA: (width, height, pixels).
fn screenshot(browser: &Path, work: &Path, url: &str, budget_ms: u32) -> (u32, u32, Vec<u8>) {
    let png_path = work.join(format!("shot-{budget_ms}.png"));
    let _ = std::fs::remove_file(&png_path);
    let run = headless(
        browser,
        work,
        budget_ms,
        &[
            "--window-size=800,600".to_string(),
            format!("--screenshot={}", png_path.display()),
        ],
        url,
    );
    assert!(
        console_lines(&run.stderr).is_empty(),
        "{url}: {:?}",
        console_lines(&run.stderr)
    );
    let file = std::fs::File::open(&png_path)
        .unwrap_or_else(|e| panic!("{url}: no screenshot {}: {e}", png_path.display()));
    let mut decoder = png::Decoder::new(file);
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::ALPHA);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Rgba, png::BitDepth::Eight),
        "{url}: the screenshot decodes to 8-bit RGBA"
    );
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// Checks two screenshots of one animation: each shows a drawing with the robot in it, and they differ.
fn check_plays(name: &str, a: &(u32, u32, Vec<u8>), b: &(u32, u32, Vec<u8>)) {
    assert_eq!((a.0, a.1), (b.0, b.1), "{name}: screenshots of one size");
    let pixels = (a.0 * a.1) as usize;
    for (label, shot) in [("early", a), ("late", b)] {
        let px = shot.2.chunks_exact(4);
        let inked = px
            .clone()
            .filter(|p| p[..3].iter().any(|&c| c < 200))
            .count();
        // the robot's blue (31, 90, 160), as the GIF draws it
        let blue = px
            .filter(|p| p[0].abs_diff(31) < 25 && p[1].abs_diff(90) < 25 && p[2].abs_diff(160) < 25)
            .count();
        assert!(
            inked > pixels / 100,
            "{name}, {label}: only {inked} of {pixels} pixels are not white"
        );
        assert!(
            blue > 200,
            "{name}, {label}: only {blue} pixels of the robot's blue"
        );
    }
    let changed =
        a.2.chunks_exact(4)
            .zip(b.2.chunks_exact(4))
            .filter(|(p, q)| p != q)
            .count();
    assert!(
        changed > 200,
        "{name}: the screenshots at two times differ in only {changed} pixels"
    );
}

/// A short Fig 5 run (-2 to 1.5 s: the first step happens at 1 s) animated to `file` at 10 fps.
fn animation(work: &Path, file: &str) -> PathBuf {
    let tiptoe = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_tiptoe"))
            .args(args)
            .current_dir(root())
            .output()
            .expect("run tiptoe");
        assert!(
            out.status.success(),
            "tiptoe {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let run = work.join("run");
    let run_s = run.to_str().unwrap();
    tiptoe(&[
        "run",
        "scenarios/fig05-tracking.toml",
        "--set",
        "time.end=1.5",
        "--out",
        run_s,
    ]);
    let out = work.join(file);
    let printed = tiptoe(&[
        "animate",
        run_s,
        "--out",
        out.to_str().unwrap(),
        "--fps",
        "10",
        "--size",
        "480,360",
    ]);
    // 3.5 s at 10 fps in real time: 36 frames
    assert!(printed.contains("36 frames"), "{printed}");
    out
}

fn file_url(p: &Path) -> String {
    format!("file://{}", p.canonicalize().unwrap().display())
}

#[test]
fn the_html_animation_runs_its_script_and_plays_in_a_browser() {
    let Some(browser) = chromium("the_html_animation_runs_its_script_and_plays_in_a_browser")
    else {
        return;
    };
    let work = temp_dir("html");
    let url = file_url(&animation(&work, "a.html"));
    // the player marks the frame it drew on the canvas: after 1.05 s at 10 fps, about frame 10 (fewer
    // if part of the budget went by while the page loaded). Headless Chromium's virtual time is no
    // exact clock (frame 11 was seen on a loaded machine), so this checks that the player advanced
    // and stays in its 36 frames; the rate is checked where it is set (the frame times in the
    // page's data, crates/tiptoe-sim/tests/animate.rs)
    let run = headless(&browser, &work, 1050, &["--dump-dom".to_string()], &url);
    assert!(
        console_lines(&run.stderr).is_empty(),
        "the page logged: {:?}",
        console_lines(&run.stderr)
    );
    let frame: usize = run
        .stdout
        .split("data-frame=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the player drew no frame; the DOM:\n{}", run.stdout));
    assert!(
        (1..36).contains(&frame),
        "after 1.05 s of virtual time at 10 fps the player shows frame {frame}, not 1 to 35"
    );
    // its clock says the same, of the 36 frames
    let clock = format!("frame {} of 36", frame + 1);
    assert!(run.stdout.contains(&clock), "no {clock:?} in the DOM");
    // before the step (t = -1.5 s) and during it (t = 1.1 s): the robot has moved
    let early = screenshot(&browser, &work, &url, 500);
    let late = screenshot(&browser, &work, &url, 3100);
    check_plays("HTML", &early, &late);
    std::fs::remove_dir_all(&work).unwrap();
}

#[test]
fn the_svg_animation_plays_in_a_browser_without_a_script() {
    let Some(browser) = chromium("the_svg_animation_plays_in_a_browser_without_a_script") else {
        return;
    };
    let work = temp_dir("svg");
    let url = file_url(&animation(&work, "a.svg"));
    let early = screenshot(&browser, &work, &url, 500);
    let late = screenshot(&browser, &work, &url, 3100);
    check_plays("SVG", &early, &late);
    std::fs::remove_dir_all(&work).unwrap();
}
