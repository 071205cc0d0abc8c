//! End to end: `proof view` in a real X server (Xvfb), `proof render --turntable` and
//! `proof render --pixel`, run as a user runs them, through the built binary.
//!
//! The viewer tests need `Xvfb` (Debian: `xvfb`); without it they say so on stderr and pass,
//! so `cargo test` works on a machine with no X. The window grab also needs ImageMagick's
//! `import`, and the mouse and key checks `xdotool`; each part is skipped with a message
//! when its tool is missing. CI installs all three.
//!
//! Each test starts its own Xvfb on a display it picks itself (`-displayfd`), so tests can
//! run in parallel, and stops it (by its own child handle) when done. With no window
//! manager, X puts the window at the root's origin, so the window's pixels are the root
//! window's top-left `W×H`.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod common;
use common::{proof, Scratch};

fn on_path(tool: &str) -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(tool).is_file()))
}

/// An X server of our own.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// `None` (after saying why) when Xvfb is not installed.
    fn start(test: &str) -> Option<Xvfb> {
        if !on_path("Xvfb") {
            eprintln!("{test}: skipped: Xvfb is not installed (Debian: apt-get install xvfb)");
            return None;
        }
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "800x600x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        // Xvfb writes the display number it chose once it accepts connections.
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("piped"))
            .read_line(&mut line)
            .expect("Xvfb reports its display");
        let number = line.trim();
        assert!(!number.is_empty(), "Xvfb did not report a display");
        Some(Xvfb {
            child,
            display: format!(":{number}"),
        })
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", &self.display);
        c
    }

    fn proof(&self) -> Command {
        let mut c = proof();
        c.env("DISPLAY", &self.display);
        c
    }

    /// The root window's top-left `w × h` as RGB, through `import`.
    fn grab(&self, dir: &Scratch, w: u32, h: u32) -> Vec<u8> {
        let path = dir.path("root.png");
        let status = self
            .command("import")
            .args([
                "-window",
                "root",
                "-crop",
                &format!("{w}x{h}+0+0"),
                "+repage",
            ])
            .arg(format!("PNG24:{}", path.display()))
            .status()
            .expect("import runs");
        assert!(status.success(), "import failed");
        let (gw, gh, rgb) = proof::frame::read_png_rgb8(&path).expect("import wrote a PNG");
        assert_eq!((gw, gh), (w, h), "the grab's size");
        rgb
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn ok(output: Output, what: &str) -> Output {
    assert!(
        output.status.success(),
        "{what} failed: {}\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn render_reference(dir: &Scratch, size: &str) -> PathBuf {
    let path = dir.path("render.png");
    ok(
        proof()
            .args(["render", "--size", size, "-o"])
            .arg(&path)
            .output()
            .unwrap(),
        "proof render",
    );
    path
}

fn decoded(path: &Path) -> (u32, u32, Vec<u8>) {
    proof::frame::read_png_rgb8(path).expect("a PNG")
}

/// Largest channel difference and the mean absolute difference.
fn difference(a: &[u8], b: &[u8]) -> (u8, f64) {
    assert_eq!(a.len(), b.len());
    let max = a
        .iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0);
    let sum: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    (max, sum as f64 / a.len().max(1) as f64)
}

#[test]
fn view_screenshot_is_proof_render_byte_for_byte() {
    let Some(x) = Xvfb::start("view_screenshot_is_proof_render_byte_for_byte") else {
        return;
    };
    let dir = Scratch::new("view-shot");
    let shot = dir.path("shot.png");
    ok(
        x.proof()
            .args(["view", "--frames", "3", "--screenshot"])
            .arg(&shot)
            .output()
            .unwrap(),
        "proof view",
    );
    let reference = render_reference(&dir, "512x512");
    let (a, b) = (
        std::fs::read(&shot).unwrap(),
        std::fs::read(&reference).unwrap(),
    );
    assert!(
        a == b,
        "the screenshot differs from proof render of the same view and size"
    );
}

/// Output of a running child, collected by a thread.
fn collect(stream: impl Read + Send + 'static) -> Arc<Mutex<String>> {
    let text = Arc::new(Mutex::new(String::new()));
    let sink = text.clone();
    std::thread::spawn(move || {
        let mut reader = BufReader::new(stream);
        let mut line = String::new();
        while reader.read_line(&mut line).unwrap_or(0) > 0 {
            sink.lock().unwrap().push_str(&line);
            line.clear();
        }
    });
    text
}

fn wait_until(timeout: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

/// A viewer left running, ended (by its handle) if the test did not end it.
struct Viewer {
    child: Child,
    stdout: Arc<Mutex<String>>,
    stderr: Arc<Mutex<String>>,
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The window really shows the frame buffer; clicks pick, keys switch, drags orbit, Q quits.
#[test]
fn view_window_shows_the_frame_and_answers_mouse_and_keys() {
    const TEST: &str = "view_window_shows_the_frame_and_answers_mouse_and_keys";
    let Some(x) = Xvfb::start(TEST) else {
        return;
    };
    if !on_path("import") {
        eprintln!("{TEST}: skipped: ImageMagick's import is not installed");
        return;
    }
    let dir = Scratch::new("view-window");
    let (_, _, reference) = decoded(&render_reference(&dir, "320x240"));
    let mut child = x
        .proof()
        .args(["view", "--size", "320x240"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = collect(child.stdout.take().unwrap());
    let stderr = collect(child.stderr.take().unwrap());
    let mut viewer = Viewer {
        child,
        stdout,
        stderr,
    };

    // The window region of the screen is the frame (tolerance: nothing should differ, but
    // the grab goes through the X server's visual and ImageMagick).
    let mut last = (255, 255.0);
    let shown = wait_until(Duration::from_secs(30), || {
        last = difference(&x.grab(&dir, 320, 240), &reference);
        last.0 <= 2 && last.1 < 0.05
    });
    assert!(
        shown,
        "the window never showed the frame (max, mean difference {last:?})"
    );
    assert!(
        viewer.stderr.lock().unwrap().contains("left drag"),
        "controls on stderr"
    );

    if !on_path("xdotool") {
        eprintln!("{TEST}: mouse and key checks skipped: xdotool is not installed");
        return;
    }
    let xdotool = |args: &[&str]| {
        let status = x.command("xdotool").args(args).status().unwrap();
        assert!(status.success(), "xdotool {args:?}");
    };

    // With no window manager nothing gives the window the keyboard: focus it, as a click
    // would under one.
    xdotool(&["search", "--name", "^proof view", "windowfocus"]);

    // A click prints the pixel's list.
    xdotool(&["mousemove", "160", "120", "click", "1"]);
    let picked = wait_until(Duration::from_secs(20), || {
        viewer
            .stdout
            .lock()
            .unwrap()
            .contains("pixel (160, 120) of 320x240")
    });
    assert!(picked, "no pick report: {}", viewer.stdout.lock().unwrap());
    assert!(viewer.stdout.lock().unwrap().contains("#0   object"));

    // W adds the wireframe: the picture changes and the viewer says so.
    xdotool(&["key", "w"]);
    let wired = wait_until(Duration::from_secs(20), || {
        viewer.stderr.lock().unwrap().contains("wireframe on")
            && difference(&x.grab(&dir, 320, 240), &reference).1 > 0.5
    });
    assert!(wired, "W did not show the wireframe");
    xdotool(&["key", "w"]);

    // A left drag orbits: the view differs from the reference.
    xdotool(&["mousemove", "100", "120", "mousedown", "1"]);
    xdotool(&[
        "mousemove",
        "140",
        "120",
        "mousemove",
        "200",
        "130",
        "mouseup",
        "1",
    ]);
    let turned = wait_until(Duration::from_secs(20), || {
        viewer.stderr.lock().unwrap().contains("wireframe off")
            && difference(&x.grab(&dir, 320, 240), &reference).1 > 0.5
    });
    assert!(turned, "the drag did not turn the view");

    // R puts the camera back: the window is the reference again.
    xdotool(&["key", "r"]);
    let home = wait_until(Duration::from_secs(20), || {
        difference(&x.grab(&dir, 320, 240), &reference).0 <= 2
    });
    assert!(home, "R did not restore the scene's view");

    // Q ends the program cleanly.
    xdotool(&["key", "q"]);
    let ended = wait_until(Duration::from_secs(20), || {
        matches!(viewer.child.try_wait(), Ok(Some(_)))
    });
    assert!(ended, "Q did not end the viewer");
    let status = viewer.child.wait().unwrap();
    assert!(status.success(), "the viewer exited with {status}");
}

#[test]
fn turntable_is_an_apng_whose_first_frame_is_proof_render() {
    let dir = Scratch::new("turntable");
    let reference = render_reference(&dir, "96x96");
    let apng = dir.path("turn.png");
    ok(
        proof()
            .args(["render", "--size", "96x96", "--turntable", "6", "-o"])
            .arg(&apng)
            .output()
            .unwrap(),
        "proof render --turntable",
    );

    let decoder = png::Decoder::new(BufReader::new(std::fs::File::open(&apng).unwrap()));
    let mut reader = decoder.read_info().expect("a PNG");
    let control = reader
        .info()
        .animation_control
        .expect("an animated PNG (acTL)");
    assert_eq!(control.num_frames, 6);
    let mut frames = Vec::new();
    for _ in 0..6 {
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).expect("a frame");
        assert_eq!((info.width, info.height), (96, 96));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        frames.push(buf);
    }
    let (_, _, first) = decoded(&reference);
    assert!(frames[0] == first, "frame 0 differs from proof render");
    assert!(frames[1..].iter().all(|f| *f != first), "the camera turns");

    // A PNG sequence: frame 0 is the same file as proof render's.
    let seq = dir.path("frames");
    ok(
        proof()
            .args([
                "render",
                "--size",
                "96x96",
                "--turntable",
                "3",
                "--frames-dir",
            ])
            .arg(&seq)
            .output()
            .unwrap(),
        "proof render --frames-dir",
    );
    let frame0 = std::fs::read(seq.join("frame_0000.png")).unwrap();
    assert!(frame0 == std::fs::read(&reference).unwrap());
    assert!(seq.join("frame_0002.png").is_file() && !seq.join("frame_0003.png").exists());
}

#[test]
fn render_pixel_prints_the_list() {
    let dir = Scratch::new("pixel");
    let out = ok(
        proof()
            .args(["render", "--size", "96x96", "--pixel", "48,48", "-o"])
            .arg(dir.path("p.png"))
            .output()
            .unwrap(),
        "proof render --pixel",
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("pixel (48, 48) of 96x96"), "{text}");
    assert!(
        text.contains("#0   object") && text.contains("shaded ("),
        "{text}"
    );
    assert!(text.contains("frame buffer (tent filter)"), "{text}");

    let out = proof()
        .args(["render", "--size", "96x96", "--pixel", "96,0", "-o"])
        .arg(dir.path("p.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside the 96x96 image"));
}

/// A field of `/proc/PID/status` in KiB (`VmRSS`, `VmHWM`), if the system has `/proc`.
fn proc_status_kib(pid: u32, field: &str) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// CPU seconds (user + system) the process has used, from `/proc/PID/stat`.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// The viewer, rendering continuously, does not grow its memory: its resident set size
/// late in a 24-second run is within a small slack of what it was after a warm-up.
/// (The manual soak of several minutes is in docs/hardening-geometry.md.)
#[test]
fn view_running_continuously_does_not_grow_memory() {
    const TEST: &str = "view_running_continuously_does_not_grow_memory";
    let Some(x) = Xvfb::start(TEST) else {
        return;
    };
    let child = x
        .proof()
        .args(["view", "--size", "128x128", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut viewer = Viewer {
        child,
        stdout: Arc::new(Mutex::new(String::new())),
        stderr: Arc::new(Mutex::new(String::new())),
    };
    viewer.stderr = collect(viewer.child.stderr.take().unwrap());
    if proc_status_kib(pid, "VmRSS:").is_none() {
        eprintln!("{TEST}: skipped: no /proc/PID/status on this system");
        return;
    }
    let sample = |label: &str| {
        let rss = proc_status_kib(pid, "VmRSS:").expect("the viewer is running");
        let cpu = cpu_seconds(pid).expect("the viewer is running");
        eprintln!("{TEST}: {label}: VmRSS {rss} KiB, CPU {cpu:.1} s");
        (rss, cpu)
    };
    std::thread::sleep(Duration::from_secs(6));
    let (warm, cpu_warm) = sample("after 6 s");
    let mut peak = warm;
    for k in 1..=6 {
        std::thread::sleep(Duration::from_secs(3));
        peak = peak.max(sample(&format!("after {} s", 6 + 3 * k)).0);
    }
    let (late, cpu_late) = sample("at the end");
    assert!(
        matches!(viewer.child.try_wait(), Ok(None)),
        "the viewer ended early: {}",
        viewer.stderr.lock().unwrap()
    );
    // It really was rendering all along (a frame at 128x128 takes milliseconds).
    assert!(
        cpu_late - cpu_warm > 1.0,
        "the viewer used only {:.2} CPU seconds in 18 s",
        cpu_late - cpu_warm
    );
    const SLACK_KIB: u64 = 4 * 1024;
    assert!(
        late <= warm + SLACK_KIB && peak <= warm + SLACK_KIB,
        "VmRSS grew from {warm} KiB to {late} KiB (peak {peak} KiB)"
    );
}
