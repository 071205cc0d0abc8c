//! `--memory-budget`: a scene of unbounded depth complexity renders within the budget,
//! says what it dropped, and a scene too big for the budget is refused before any work.

mod common;
use common::{proof, Scratch};

/// Runs `proof ARGS -o DIR/out.png`, expecting a refusal: exit 1 and no PNG. Returns stderr.
fn refused(name: &str, args: &[&str]) -> String {
    let scratch = Scratch::new(&format!("budget-{name}"));
    let png = scratch.path("out.png");
    let out = proof().args(args).arg("-o").arg(&png).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!png.exists());
    stderr
}

/// 3000 full-screen transparent squares: exact lists would hold 3000 entries per pixel,
/// about 190 MiB per tile in flight; under a 24 MiB budget the process stays below it.
#[test]
fn deep_transparency_stays_within_the_budget() {
    let scratch = Scratch::new("budget-layers");
    let dir = scratch.dir();
    let (png, stats) = (dir.join("layers.png"), dir.join("layers.json"));
    let budget_mib = 24.0;
    let out = proof()
        .args([
            "render",
            "stress:layers:3000",
            "--size",
            "48x48",
            "--threads",
            "2",
        ])
        .args(["--memory-budget", "24", "-o"])
        .arg(&png)
        .arg("--stats")
        .arg(&stats)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: memory budget of 24 MiB"),
        "{stderr}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let budget = &json["budget"];
    let cap = budget["list_cap"].as_u64().unwrap();
    assert!((16..3000).contains(&cap), "{budget}");
    assert!(budget["entries_dropped"].as_u64().unwrap() > 0, "{budget}");
    assert_eq!(budget["pixels_truncated"].as_u64().unwrap(), 48 * 48);
    assert_eq!(json["mean_list_length"].as_f64().unwrap(), cap as f64);
    let peak = json["peak_memory_mib"].as_f64().unwrap();
    assert!(peak < budget_mib, "peak {peak} MiB over the budget");
    assert!(png.exists());
}

#[test]
fn a_scene_too_big_for_the_budget_is_refused_before_any_work() {
    let stderr = refused(
        "refused",
        &["render", "stress:slivers:200000", "--memory-budget", "16"],
    );
    assert!(
        stderr.contains("stress:slivers:200000: the scene needs about")
            && stderr.contains("over the memory budget of 16 MiB"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
}

/// The simulator keeps the whole frame's lists: a frame whose lists exceed the budget is
/// refused before it is simulated.
#[test]
fn the_simulator_refuses_lists_beyond_the_budget() {
    let stderr = refused(
        "simulate",
        &[
            "simulate",
            "stress:layers:400",
            "--size",
            "32x32",
            "--memory-budget",
            "1",
        ],
    );
    assert!(
        // 400 layers at 1024 pixels, and a second entry per layer along the diagonal.
        stderr.contains("the simulator keeps all 422400 list entries of the frame")
            && stderr.contains("over the memory budget of 1 MiB"),
        "{stderr}"
    );
}
