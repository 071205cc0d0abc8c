//! The simulator against the library: its lists are the list rule's for every pixel, and
//! the frame buffer made from them is bit-identical to the renderer's at 1 and 2 threads.
//! Scenes are small and built in (no files from outside the repository).

use std::path::Path;

use proof::geometry::{geometry_processor, FrameSetup};
use proof::render::{pixel_list, Renderer};
use proof::scene::{parse_scene, ClassifierKind, Scene};
use proof_sim::sweep::teapot_scene;
use proof_sim::{plan, simulate, OppConfig, Remedy, SimConfig};

fn scene(text: &str) -> Scene {
    parse_scene(text, Path::new("sim-test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// Overlapping inline triangles in `pixels` projection, one of them transparent.
fn triangles(classifier: &str, filter: &str) -> Scene {
    scene(&format!(
        r#"
[image]
width = 24
height = 20
background = [0.1, 0.2, 0.3]
[camera]
projection = "pixels"
[shading]
model = "unlit"
[filter]
kind = "{filter}"
[opp]
classifier = "{classifier}"
[[objects]]
triangles = [ [[1.0, 1.0, 0.5], [20.0, 2.5, 0.5], [4.0, 18.0, 0.5]],
              [[3.3, 0.2, 0.2], [23.0, 9.0, 0.7], [10.0, 19.5, 0.4]] ]
material = {{ kd = [1.0, 0.5, 0.25] }}
[[objects]]
triangles = [ [[0.0, 5.0, 0.3], [24.0, 5.0, 0.3], [12.0, 15.0, 0.3]] ]
material = {{ kd = [0.2, 0.9, 0.4], opacity = 0.5 }}
[[objects]]
triangles = [ [[-5.0, -5.0, 0.9], [30.0, -5.0, 0.9], [-5.0, 30.0, 0.9]],
              [[6.5, 6.5, 0.1], [9.5, 6.5, 0.1], [6.5, 9.5, 0.1]] ]
material = {{ kd = [0.7, 0.7, 0.7] }}
"#
    ))
}

fn builtin(mesh: &str, size: u32) -> Scene {
    scene(&format!(
        r#"
[image]
width = {size}
height = {size}
[shading]
model = "phong"
[[objects]]
mesh = "builtin:{mesh}"
subdivisions = 6
material = {{ kd = [0.8, 0.5, 0.3], ks = 0.5, m = 20.0, opacity = 1.0 }}
[[objects]]
mesh = "builtin:sphere"
subdivisions = 8
transform = {{ translate = [0.3, 0.2, 0.4], scale = 0.6 }}
material = {{ kd = [0.2, 0.4, 0.9], opacity = 0.6 }}
"#
    ))
}

fn small_teapot(size: u32) -> Scene {
    let mut s = teapot_scene(3).unwrap();
    s.image.width = size;
    s.image.height = size;
    s
}

fn run(setup: &FrameSetup, cfg: &SimConfig) -> proof_sim::Simulation {
    simulate(setup, cfg, plan(setup, cfg), &mut |_| {})
}

fn assert_lists_follow_the_rule(setup: &FrameSetup, sim: &proof_sim::Simulation, what: &str) {
    let w = setup.width as i32;
    for (p, list) in sim.opp.lists.iter().enumerate() {
        let (i, j) = (p as i32 % w, p as i32 / w);
        assert_eq!(
            list,
            &pixel_list(setup, i, j),
            "{what}: pixel ({i}, {j}) list differs from the list rule"
        );
    }
}

fn assert_frame_matches_renderer(scene: &Scene, setup: &FrameSetup, sim: &proof_sim::Simulation) {
    let (frame, _) = sim.frame(setup);
    for threads in [1, 2] {
        let rendered = Renderer::new(threads).render(scene).frame;
        assert!(
            frame.bits() == rendered.bits(),
            "frame buffer differs from Renderer::new({threads})"
        );
    }
}

fn configs() -> Vec<(String, SimConfig)> {
    let mut out = vec![("default".to_string(), SimConfig::default())];
    for (ops, remedy) in [(Some(2), Remedy::Feedback), (Some(3), Remedy::Reuse)] {
        out.push((
            format!("{} OPs, {}", ops.unwrap(), remedy.name()),
            SimConfig {
                opp: OppConfig {
                    ops,
                    remedy,
                    fifo_depth: 0,
                    ..OppConfig::default()
                },
                ..SimConfig::default()
            },
        ));
    }
    out
}

#[test]
fn lists_follow_the_list_rule_for_every_classifier_and_remedy() {
    for classifier in ClassifierKind::ALL {
        for filter in ["box", "tent", "center"] {
            let scene = triangles(classifier.name(), filter);
            let setup = geometry_processor(&scene);
            assert_eq!(setup.objects.len(), 5);
            for (name, cfg) in configs() {
                let sim = run(&setup, &cfg);
                let what = format!("{} {filter} {name}", classifier.name());
                assert_lists_follow_the_rule(&setup, &sim, &what);
            }
        }
    }
}

#[test]
fn triangle_frames_are_bit_identical_to_the_renderer() {
    for classifier in ClassifierKind::ALL {
        for filter in ["box", "tent", "center"] {
            let scene = triangles(classifier.name(), filter);
            let setup = geometry_processor(&scene);
            for (_, cfg) in configs() {
                let sim = run(&setup, &cfg);
                assert_frame_matches_renderer(&scene, &setup, &sim);
            }
        }
    }
}

#[test]
fn builtin_meshes_are_bit_identical_to_the_renderer() {
    for mesh in ["sphere", "cube", "teapot"] {
        let scene = builtin(mesh, 64);
        let setup = geometry_processor(&scene);
        for (name, cfg) in configs() {
            let cfg = SimConfig {
                opp: OppConfig {
                    ops: cfg.opp.ops.map(|n| n * 40),
                    ..cfg.opp
                },
                ..cfg
            };
            let sim = run(&setup, &cfg);
            assert_lists_follow_the_rule(&setup, &sim, &format!("{mesh} {name}"));
            assert_frame_matches_renderer(&scene, &setup, &sim);
        }
    }
}

#[test]
fn the_teapot_is_bit_identical_to_the_renderer() {
    let scene = small_teapot(96);
    let setup = geometry_processor(&scene);
    let sim = run(&setup, &SimConfig::default());
    assert_lists_follow_the_rule(&setup, &sim, "teapot");
    assert_frame_matches_renderer(&scene, &setup, &sim);
}

#[test]
fn the_default_teapot_at_512_is_bit_identical_to_the_renderer() {
    let scene = proof::scene::default_scene();
    let setup = geometry_processor(&scene);
    let sim = run(&setup, &SimConfig::default());
    assert_frame_matches_renderer(&scene, &setup, &sim);
}

#[test]
fn intersection_anti_aliasing_is_modelled_too() {
    for mesh in ["cube", "teapot"] {
        let mut scene = builtin(mesh, 48);
        scene.intersection_aa = true;
        let setup = geometry_processor(&scene);
        for (name, cfg) in configs() {
            let sim = run(&setup, &cfg);
            assert_lists_follow_the_rule(&setup, &sim, &format!("{mesh} {name} intersection-aa"));
            assert_frame_matches_renderer(&scene, &setup, &sim);
        }
    }
}
