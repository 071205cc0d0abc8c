//! `proof render` on bad input: a one-line error naming the file and the place, a non-zero
//! exit, no panic, and no PNG — whole or not at all. The malformed scenes and meshes are the
//! corpus in `tests/corpus/`, each with its expected error beside it.

use std::path::{Path, PathBuf};

mod common;
use common::{proof, Scratch};

/// Writes `contents` to `dir/file`, runs `proof render` on it and returns (success,
/// stderr, whether the PNG exists).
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

/// The malformed-input corpus: `tests/corpus/NAME.expected` describes the case `NAME` (a
/// file, a directory, or nothing at all for a missing file) by the place its error must
/// name (`place: line 3, column 1`, or `place: -` when the file itself is all there is
/// to name: missing, empty, a directory) and the words it must say (`says: …`, any
/// number of lines). See `tests/corpus/README.md`.
fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

struct Expected {
    place: Option<String>,
    says: Vec<String>,
}

fn expected(file: &Path) -> Expected {
    let text = std::fs::read_to_string(file).unwrap();
    let mut out = Expected {
        place: None,
        says: Vec::new(),
    };
    for line in text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
    {
        match line.split_once(": ").or_else(|| line.split_once(':')) {
            Some(("place", "-")) => {}
            Some(("place", p)) => out.place = Some(p.to_string()),
            Some(("says", s)) => out.says.push(s.to_string()),
            _ => panic!("{}: bad line {line:?}", file.display()),
        }
    }
    out
}

/// Runs `proof render CASE -o OUT` and returns what is wrong with the result, if anything.
fn check_case(case: &Path, out_dir: &Path, expected: &Expected) -> Result<(), String> {
    let name = case.file_name().unwrap().to_string_lossy().into_owned();
    let out = out_dir.join(format!("{name}.png"));
    let result = proof()
        .arg("render")
        .arg(case)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    let mut problems = Vec::new();
    match result.status.code() {
        Some(0) => problems.push("exit 0".to_string()),
        Some(101) => problems.push("exit 101 (a panic)".to_string()),
        None => problems.push(format!("killed: {}", result.status)),
        Some(_) => {}
    }
    if stderr.contains("panicked") {
        problems.push("panicked".into());
    }
    if out.exists() {
        problems.push("a PNG was written".into());
    }
    let lines: Vec<&str> = stderr.lines().collect();
    match lines.as_slice() {
        [line] => {
            if !line.starts_with("proof: error: ") {
                problems.push("not a `proof: error:` line".into());
            }
            if !line.contains(&name) {
                problems.push(format!("does not name `{name}`"));
            }
            if let Some(place) = &expected.place {
                if !line.contains(&format!(":{place}")) {
                    problems.push(format!("does not name the place `{place}`"));
                }
            }
            for words in &expected.says {
                if !line.contains(words.as_str()) {
                    problems.push(format!("does not say `{words}`"));
                }
            }
        }
        _ => problems.push(format!("{} lines on stderr", lines.len())),
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{name}: {}\n    stderr: {stderr}",
            problems.join("; ")
        ))
    }
}

#[test]
fn every_corpus_case_is_a_one_line_error_naming_file_and_place() {
    let scratch = Scratch::new("bad-input-corpus");
    let dir = scratch.dir();
    let mut cases: Vec<PathBuf> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "expected"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 50, "only {} corpus cases", cases.len());
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|exp| check_case(&exp.with_extension(""), dir, &expected(exp)).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} corpus cases fail:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn every_corpus_file_has_its_expected_error() {
    // A file dropped into the corpus without its `.expected` would never be run.
    for entry in std::fs::read_dir(corpus()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".expected") || name == "README.md" {
            continue;
        }
        let sidecar = corpus().join(format!("{name}.expected"));
        assert!(sidecar.exists(), "{name} has no {name}.expected");
    }
}

#[test]
fn a_missing_scene_or_an_unwritable_output_fails_before_any_work() {
    let scratch = Scratch::new("bad-input-paths");
    let dir = scratch.dir();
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
        .arg(dir)
        .arg("-o")
        .arg(dir.join("y.png"))
        .output()
        .unwrap();
    assert!(!result.status.success());
    assert!(!dir.join("y.png").exists());
}

#[test]
fn bad_geometry_in_a_valid_file_is_skipped_with_a_count() {
    let scratch = Scratch::new("bad-input-geometry");
    let dir = scratch.dir();
    let scene = b"[image]\nwidth = 32\nheight = 32\n[camera]\nprojection = \"pixels\"\n[[objects]]\ntriangles = [\
        [[0.0, 0.0, 0.5], [nan, 1.0, 0.5], [2.0, 20.0, 0.5]], \
        [[0.0, 0.0, 0.5], [inf, 0.0, 0.5], [0.0, 9.0, 0.5]], \
        [[1.0, 1.0, 0.5], [2.0, 2.0, 0.5], [3.0, 3.0, 0.5]], \
        [[0.0, 0.0, 0.5], [1e30, 0.0, 0.5], [0.0, 1e30, 0.5]], \
        [[0.0, 0.0, 0.5], [30.0, 0.0, 0.5], [0.0, 30.0, 0.5]]]\n";
    let (ok, stderr, png) = render(dir, "geometry.toml", scene);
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
    let scratch = Scratch::new("bad-input-unrepresentable");
    let dir = scratch.dir();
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
}
