//! `proof render` on bad input: a one-line error naming the file and the place, a non-zero
//! exit, no panic, and no PNG — whole or not at all.

use std::path::{Path, PathBuf};
use std::process::Command;

fn proof() -> Command {
    Command::new(env!("CARGO_BIN_EXE_proof"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("proof-bad-input-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `proof render FILE -o OUT` and returns (success, stderr, whether OUT exists).
fn render(dir: &Path, file: &str, contents: &[u8]) -> (bool, String, bool) {
    let scene = dir.join(file);
    std::fs::write(&scene, contents).unwrap();
    let out = dir.join(format!("{file}.png"));
    let result = proof()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    (
        result.status.success(),
        String::from_utf8_lossy(&result.stderr).into_owned(),
        out.exists(),
    )
}

fn assert_clean_error(
    what: &str,
    (ok, stderr, png): (bool, String, bool),
    file: &str,
    place: &str,
) {
    assert!(!ok, "{what}: must fail");
    assert!(!png, "{what}: no PNG may be written");
    assert!(!stderr.contains("panicked"), "{what}: panicked: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: one line, got {stderr}");
    assert!(
        lines[0].contains(file) && lines[0].contains(place),
        "{what}: expected {file} and {place} in {stderr}"
    );
}

#[test]
fn malformed_scenes_and_meshes_are_one_line_errors() {
    let dir = temp_dir("scenes");
    assert_clean_error(
        "bad value",
        render(&dir, "value.toml", b"[image]\nwidth = \"big\"\n"),
        "value.toml",
        "line 2",
    );
    assert_clean_error(
        "unknown key",
        render(&dir, "key.toml", b"[image]\nwidht = 5\n"),
        "key.toml",
        "widht",
    );
    assert_clean_error(
        "out of range",
        render(&dir, "range.toml", b"[image]\nwidth = 0\n"),
        "range.toml",
        "[image] width",
    );
    assert_clean_error(
        "not TOML",
        render(&dir, "garbage.toml", b"[[[ \x00\x01"),
        "garbage.toml",
        "line 1",
    );
    assert_clean_error(
        "empty scene",
        render(&dir, "empty.toml", b"[image]\nwidth = 8\n"),
        "empty.toml",
        "no triangles",
    );
    assert_clean_error(
        "bad OBJ line",
        render(&dir, "bad.obj", b"v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n"),
        "bad.obj",
        "line 2",
    );
    assert_clean_error(
        "OBJ index",
        render(&dir, "index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
        "index.obj",
        "line 4",
    );
    let missing_mesh = b"[[objects]]\nmesh = \"nowhere.obj\"\n";
    assert_clean_error(
        "missing mesh",
        render(&dir, "missing.toml", missing_mesh),
        "nowhere.obj",
        "not found",
    );
}

#[test]
fn a_missing_scene_or_an_unwritable_output_fails_before_any_work() {
    let dir = temp_dir("paths");
    let result = proof()
        .arg("render")
        .arg(dir.join("nothing.toml"))
        .arg("-o")
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("nothing.toml"));
    let result = proof()
        .args(["render", "-o"])
        .arg(dir.join("no/such/dir/x.png"))
        .output()
        .unwrap();
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("cannot write output"));
    // A directory where the scene should be.
    let result = proof()
        .arg("render")
        .arg(&dir)
        .arg("-o")
        .arg(dir.join("y.png"))
        .output()
        .unwrap();
    assert!(!result.status.success());
    assert!(!dir.join("y.png").exists());
}

#[test]
fn bad_geometry_in_a_valid_file_is_skipped_with_a_count() {
    let dir = temp_dir("geometry");
    let scene = b"[image]\nwidth = 32\nheight = 32\n[camera]\nprojection = \"pixels\"\n[[objects]]\ntriangles = [\
        [[0.0, 0.0, 0.5], [nan, 1.0, 0.5], [2.0, 20.0, 0.5]], \
        [[0.0, 0.0, 0.5], [inf, 0.0, 0.5], [0.0, 9.0, 0.5]], \
        [[1.0, 1.0, 0.5], [2.0, 2.0, 0.5], [3.0, 3.0, 0.5]], \
        [[0.0, 0.0, 0.5], [1e30, 0.0, 0.5], [0.0, 1e30, 0.5]], \
        [[0.0, 0.0, 0.5], [30.0, 0.0, 0.5], [0.0, 30.0, 0.5]]]\n";
    let (ok, stderr, png) = render(&dir, "geometry.toml", scene);
    assert!(ok, "{stderr}");
    assert!(png);
    assert!(
        stderr.contains("skipped 2 primitives with NaN or infinite"),
        "{stderr}"
    );
    assert!(
        stderr.contains("skipped 1 primitives with no area"),
        "{stderr}"
    );
}

/// What the fixed-point grid or the `f32` planes cannot hold is skipped and counted in
/// `--stats` (`geometry.unrepresentable`): here a Gouraud triangle a thousandth of a unit
/// wide under a light of 1e36, which the scene format accepts, whose colour plane would
/// overflow `f32` (docs/hardening-geometry.md).
#[test]
fn unrepresentable_geometry_is_counted_in_the_stats() {
    let dir = temp_dir("unrepresentable");
    std::fs::write(
        dir.join("tiny.obj"),
        "v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nvn 0 0 1\nvn 1 0 0\nvn 0 1 0\nf 1//1 2//2 3//3\n",
    )
    .unwrap();
    let scene = dir.join("bright.toml");
    std::fs::write(
        &scene,
        "[image]\nwidth = 24\nheight = 24\n\
         [camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [shading]\nmodel = \"gouraud\"\n\
         [[lights]]\nkind = \"directional\"\nto_light = [1.0, 1.0, 1.0]\nintensity = [1e36, 1e36, 1e36]\n\
         [[objects]]\nmesh = \"tiny.obj\"\n",
    )
    .unwrap();
    let (png, json) = (dir.join("bright.png"), dir.join("bright.json"));
    let out = proof()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&png)
        .arg("--stats")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(png.exists());
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let geometry = &stats["geometry"];
    assert_eq!(geometry["primitives"], 1, "{geometry}");
    assert_eq!(geometry["unrepresentable"], 1, "{geometry}");
    assert_eq!(geometry["objects"], 0, "{geometry}");
    let _ = std::fs::remove_dir_all(&dir);
}
