//! `proof view`: the scene in a window, rendered continuously by the renderer, with a camera
//! you turn with the mouse and keys that switch the pipeline's options live.
//!
//! In: a scene (the shared [`SceneArgs`]). Out: a window (winit + softbuffer, X11) that shows
//! the frame buffer; pick reports on stdout; with `--screenshot`, a PNG of a frame shown.
//!
//! What the window shows is the frame buffer encoded exactly as `proof render` writes it
//! (`scene.image.encoding`: linear by default, as the peer renderer writes; a scene with
//! `encoding = "srgb"` is shown in sRGB), one window pixel per frame-buffer pixel: the
//! image follows the window's size. So `--frames N --screenshot FILE` saves the very bytes
//! the window was given, and that file equals `proof render` of the same scene and size.
//!
//! The loop is the simplest that stays responsive: each redraw runs the geometry processor
//! and the pixel stages on the renderer's threads, presents, and asks for the next redraw;
//! input that arrives meanwhile is handled between frames. The [`View`] owns the scene being
//! shown and changes it in place (camera, size, options, opacities, wireframe models), so a
//! frame costs no copy of the meshes; it has no window in it and is tested on its own.
//! `S` cycles through `ShadingModel::ALL`, so every shading algorithm the library has is
//! one key away.

use std::num::NonZeroU32;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use glam::{Quat, Vec3};
use proof::filter::entry_mask;
use proof::frame::FrameBuffer;
use proof::geometry::FrameSetup;
use proof::render::{pixel_list, Renderer};
use proof::scene::{
    ClassifierKind, FilterKind, Material, Mesh, Model, Projection, Scene, ShadingModel,
    ShadingPosition,
};
use proof::stats::FrameStats;
use winit::application::ApplicationHandler;
use winit::dpi::{PhysicalPosition, PhysicalSize};
use winit::event::{ElementState, KeyEvent, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::common::{self, SceneArgs};

/// The controls, printed on start and by `--help`.
pub const CONTROLS: &str = "\
Controls of the viewer window:
  left drag           orbit the camera about its target
  right/middle drag   pan
  wheel               zoom
  left click          print the pixel's list (pick) to stdout
  R                   reset the camera to the scene's
  S                   next shading algorithm (unlit, flat, gouraud, phong, fast-phong)
  N                   renormalise interpolated normals on/off
  F                   next filter (box, tent, center)
  C                   next coverage classifier (grown, refined, exact)
  T                   transparency (opacity 0.5) of the model under the cursor on/off
  A                   transparency of all models on/off
  W                   wireframe vectors over the meshes on/off
  I                   intersection anti-aliasing (per-subpixel visibility) on/off
  P                   shade partial entries at the pixel centre or the centroid
  B                   cull back faces of all models on/off (for closed meshes)
  H                   print these controls again
  Q, Esc              quit (as does closing the window)
Title bar: frames per second, triangles, mean list length, current options.
";

#[derive(clap::Args)]
#[command(after_help = CONTROLS)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub budget: common::BudgetArgs,
    /// Exit after showing N frames.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub frames: Option<u64>,
    /// Save the last frame shown (frame N with --frames) as a PNG, encoded as `proof render`
    /// writes it.
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let screenshot = args.screenshot.map(common::output_path).transpose()?;
    let scene = args.scene.load()?;
    let event_loop =
        EventLoop::new().context("cannot open a window (no X display? set DISPLAY)")?;
    eprint!("{CONTROLS}");
    let renderer = args.budget.renderer(args.threads);
    args.budget.check(&renderer, &scene, &args.scene.name())?;
    let mut app = App::new(View::new(scene), renderer);
    app.frame_limit = args.frames;
    app.screenshot = screenshot;
    event_loop
        .run_app(&mut app)
        .context("the window's event loop failed")?;
    app.finish()
}

// ---------------------------------------------------------------------------------------
// The view: the scene being shown and everything the controls change. No window here.

/// Radians of orbit per pixel of mouse movement.
const ORBIT_PER_PIXEL: f32 = 0.008;
/// Zoom factor per wheel line (below 1: closer).
const ZOOM_PER_LINE: f32 = 0.9;
/// Opacity that T and A give an opaque model (an already transparent one becomes opaque).
const SEE_THROUGH: f32 = 0.5;

/// The scene as shown, and how to get back to the scene as loaded.
pub struct View {
    /// What is rendered: the loaded scene with the controls applied; wireframe models, when
    /// on, follow the scene's own models.
    pub scene: Scene,
    /// The scene's own camera, for R.
    home: proof::scene::Camera,
    /// The scene's own models' opacities.
    own_opacity: Vec<f32>,
    /// Per own model: shown with the other opacity (T, A).
    see_through: Vec<bool>,
    /// The scene's own models (wireframe models come after them).
    own_models: usize,
    /// Built on the first W: one vector model per own model that has triangles, with the
    /// index of the model it outlines.
    wireframes: Option<Vec<(usize, Model)>>,
    pub wireframe: bool,
}

impl View {
    pub fn new(scene: Scene) -> View {
        let own_opacity: Vec<f32> = scene.models.iter().map(|m| m.material.opacity).collect();
        View {
            home: scene.camera.clone(),
            see_through: vec![false; own_opacity.len()],
            own_models: own_opacity.len(),
            own_opacity,
            wireframes: None,
            wireframe: false,
            scene,
        }
    }

    /// The frame follows the window.
    pub fn set_size(&mut self, width: u32, height: u32) {
        self.scene.image.width = width;
        self.scene.image.height = height;
    }

    /// Triangles of the scene's own models (not the wireframe's vectors).
    pub fn triangles(&self) -> usize {
        self.scene.models[..self.own_models]
            .iter()
            .map(|m| m.mesh.triangles.len())
            .sum()
    }

    /// The scene model (one of its own) a frame's model index stands for: a wireframe
    /// model stands for the model it outlines.
    pub fn own_model(&self, model: usize) -> Option<usize> {
        if model < self.own_models {
            return Some(model);
        }
        let wireframes = self.wireframes.as_ref()?;
        wireframes.get(model - self.own_models).map(|(k, _)| *k)
    }

    // --- camera -------------------------------------------------------------------------

    fn camera_moves(&self) -> bool {
        self.scene.camera.projection != Projection::Pixels
    }

    /// R: the scene's own camera, exactly.
    pub fn reset_camera(&mut self) {
        self.scene.camera = self.home.clone();
    }

    /// Left drag by `(dx, dy)` pixels: turn about `up` through the target (horizontal) and
    /// about the camera's right axis (vertical), never over the pole.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        if !self.camera_moves() {
            return;
        }
        let c = &mut self.scene.camera;
        let up = c.up.normalize_or_zero();
        let offset = c.eye - c.target;
        let Some(right) = offset.cross(up).try_normalize() else {
            return;
        };
        let turn = Quat::from_axis_angle(up, -dx * ORBIT_PER_PIXEL);
        // Keep the angle between the offset and `up` inside (0.01, π − 0.01): at the pole
        // the look-at basis would flip.
        let polar = offset.angle_between(up);
        let pitch = (dy * ORBIT_PER_PIXEL).clamp(0.01 - polar, std::f32::consts::PI - 0.01 - polar);
        let tilt = Quat::from_axis_angle(right, -pitch);
        c.eye = c.target + turn * (tilt * offset);
    }

    /// Right or middle drag: move eye and target so the point at the target follows the
    /// mouse.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        if !self.camera_moves() {
            return;
        }
        let height_px = self.scene.image.height.max(1) as f32;
        let c = &mut self.scene.camera;
        let forward = c.target - c.eye;
        let world_per_px = match c.projection {
            Projection::Perspective { fov_y_deg } => {
                2.0 * forward.length() * (fov_y_deg.to_radians() * 0.5).tan() / height_px
            }
            Projection::Orthographic { height } => height / height_px,
            Projection::Pixels => return,
        };
        let Some(right) = forward.cross(c.up).try_normalize() else {
            return;
        };
        let up = right.cross(forward).normalize_or_zero();
        let shift = (-right * dx + up * dy) * world_per_px;
        c.eye += shift;
        c.target += shift;
    }

    /// Wheel by `lines` (positive: closer). Perspective moves the eye along the view line
    /// and slides the near and far planes with it, so what was inside the depth range stays
    /// inside; orthographic scales the visible height.
    pub fn zoom(&mut self, lines: f32) {
        if !self.camera_moves() {
            return;
        }
        let factor = ZOOM_PER_LINE.powf(lines);
        let home_distance = (self.home.eye - self.home.target).length();
        let c = &mut self.scene.camera;
        match &mut c.projection {
            Projection::Perspective { .. } => {
                let offset = c.eye - c.target;
                let distance = (offset.length() * factor).max(home_distance * 1e-3);
                c.eye = c.target + offset.normalize_or_zero() * distance;
                let slide = distance - home_distance;
                // A near plane at or behind the eye is no projection; keep it in front.
                c.near = (self.home.near + slide).max(self.home.near * 0.02);
                c.far = (self.home.far + slide).max(c.near * 2.0);
            }
            Projection::Orthographic { height } => *height *= factor,
            Projection::Pixels => {}
        }
    }

    // --- options ------------------------------------------------------------------------

    /// S: the next shading algorithm.
    pub fn next_shading(&mut self) -> String {
        let s = &mut self.scene.shading;
        s.model = next(&ShadingModel::ALL, s.model);
        format!("shading {}", s.model.name())
    }

    /// N.
    pub fn toggle_normalize(&mut self) -> String {
        let s = &mut self.scene.shading;
        s.normalize = !s.normalize;
        format!(
            "normals {}",
            if s.normalize {
                "renormalised"
            } else {
                "not renormalised"
            }
        )
    }

    /// I.
    pub fn toggle_intersection_aa(&mut self) -> String {
        self.scene.intersection_aa = !self.scene.intersection_aa;
        format!(
            "intersection anti-aliasing {}",
            if self.scene.intersection_aa {
                "on"
            } else {
                "off"
            }
        )
    }

    /// P.
    pub fn toggle_shading_position(&mut self) -> String {
        let s = &mut self.scene.shading;
        s.position = match s.position {
            ShadingPosition::Centre => ShadingPosition::Centroid,
            ShadingPosition::Centroid => ShadingPosition::Centre,
        };
        format!("partial entries shaded at the {}", s.position.name())
    }

    /// F.
    pub fn next_filter(&mut self) -> String {
        self.scene.filter = next(&FilterKind::ALL, self.scene.filter);
        format!("filter {}", self.scene.filter.name())
    }

    /// C.
    pub fn next_classifier(&mut self) -> String {
        self.scene.classifier = next(&ClassifierKind::ALL, self.scene.classifier);
        format!("classifier {}", self.scene.classifier.name())
    }

    /// T: one own model between its opacity and the other one.
    pub fn toggle_see_through(&mut self, model: usize) -> String {
        self.see_through[model] = !self.see_through[model];
        self.apply_opacity(model);
        format!(
            "model {model} \"{}\": opacity {}",
            self.scene.models[model].name, self.scene.models[model].material.opacity
        )
    }

    /// A: every own model; if any is shown with its own opacity, all switch, else all
    /// switch back.
    pub fn toggle_all_see_through(&mut self) -> String {
        let on = self.see_through.iter().any(|s| !s);
        for model in 0..self.own_models {
            self.see_through[model] = on;
            self.apply_opacity(model);
        }
        format!(
            "all models {}",
            if on {
                "see-through"
            } else {
                "with their own opacity"
            }
        )
    }

    fn apply_opacity(&mut self, model: usize) {
        let own = self.own_opacity[model];
        let other = if own >= 1.0 { SEE_THROUGH } else { 1.0 };
        self.scene.models[model].material.opacity =
            if self.see_through[model] { other } else { own };
    }

    /// B: every own model; if any keeps its back faces, all cull them, else none does.
    pub fn toggle_back_faces(&mut self) -> String {
        let on = self.scene.models[..self.own_models]
            .iter()
            .any(|m| !m.cull_back_faces);
        for model in &mut self.scene.models[..self.own_models] {
            model.cull_back_faces = on;
        }
        format!("back faces {}", if on { "culled" } else { "drawn" })
    }

    /// W: vectors along every triangle edge, drawn after the scene's own models.
    pub fn toggle_wireframe(&mut self) -> String {
        self.wireframe = !self.wireframe;
        self.scene.models.truncate(self.own_models);
        if self.wireframe {
            let own = &self.scene.models[..self.own_models];
            let wireframes = self
                .wireframes
                .get_or_insert_with(|| own.iter().enumerate().filter_map(wireframe_of).collect());
            self.scene
                .models
                .extend(wireframes.iter().map(|(_, m)| m.clone()));
        }
        format!("wireframe {}", if self.wireframe { "on" } else { "off" })
    }

    /// The options, for the title bar.
    pub fn describe(&self) -> String {
        let s = &self.scene;
        let mut out = format!(
            "{}{}, {}, {}",
            s.shading.model.name(),
            if s.shading.normalize {
                ""
            } else {
                " (not normalised)"
            },
            s.filter.name(),
            s.classifier.name()
        );
        if s.intersection_aa {
            out.push_str(", intersection-aa");
        }
        if s.shading.position == ShadingPosition::Centroid {
            out.push_str(", centroid");
        }
        if self.see_through.iter().any(|&t| t) {
            out.push_str(", see-through");
        }
        if s.models.iter().any(|m| m.cull_back_faces) {
            out.push_str(", back faces culled");
        }
        if self.wireframe {
            out.push_str(", wireframe");
        }
        out
    }
}

/// The value after `current` in `all`, cyclically.
fn next<T: Copy + PartialEq>(all: &[T], current: T) -> T {
    let at = all.iter().position(|&x| x == current).unwrap_or(0);
    all[(at + 1) % all.len()]
}

/// A model of white 1-pixel vectors, one per distinct triangle edge of `model` (an edge
/// two triangles share is drawn once), over the same positions and transform; `None` for a
/// model without triangles.
pub fn wireframe_of((index, model): (usize, &Model)) -> Option<(usize, Model)> {
    if model.mesh.triangles.is_empty() {
        return None;
    }
    let mut edges: Vec<[u32; 2]> = model
        .mesh
        .triangles
        .iter()
        .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .filter(|[a, b]| a != b)
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mesh = Mesh {
        positions: model.mesh.positions.clone(),
        normals: None,
        triangles: Vec::new(),
        lines: edges,
    };
    let wire = Model {
        name: format!("{} (wireframe)", model.name),
        mesh,
        transform: model.transform,
        material: Material {
            kd: Vec3::ONE,
            ..Material::default()
        },
        width_px: 1.0,
        cull_back_faces: false,
    };
    Some((index, wire))
}

// ---------------------------------------------------------------------------------------
// The window.

/// The frame on screen: what picks and screenshots are made from.
struct Shown {
    setup: FrameSetup,
    frame: FrameBuffer,
    /// The 8-bit RGB the window was given.
    rgb: Vec<u8>,
    stats: FrameStats,
}

/// A mouse drag in progress.
#[derive(Clone, Copy, PartialEq)]
enum DragKind {
    Orbit,
    Pan,
}

struct Drag {
    kind: DragKind,
    /// Where the last movement was applied from.
    last: PhysicalPosition<f64>,
    /// Past the click threshold: a drag, not a click.
    moved: bool,
}

/// A press that moves less than this many pixels is a click.
const CLICK_SLOP: f64 = 3.0;

/// Frames per second over windows of at least this long.
const FPS_WINDOW_S: f64 = 0.5;

struct Graphics {
    window: Rc<Window>,
    surface: softbuffer::Surface<Rc<Window>, Rc<Window>>,
}

struct App {
    view: View,
    renderer: Renderer,
    graphics: Option<Graphics>,
    shown: Option<Shown>,
    cursor: Option<PhysicalPosition<f64>>,
    drag: Option<Drag>,
    frames: u64,
    frame_limit: Option<u64>,
    screenshot: Option<PathBuf>,
    fps: f64,
    fps_since: Instant,
    fps_frames: u64,
    error: Option<anyhow::Error>,
}

impl App {
    fn new(view: View, renderer: Renderer) -> App {
        App {
            view,
            renderer,
            graphics: None,
            shown: None,
            cursor: None,
            drag: None,
            frames: 0,
            frame_limit: None,
            screenshot: None,
            fps: 0.0,
            fps_since: Instant::now(),
            fps_frames: 0,
            error: None,
        }
    }

    fn open_window(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let image = &self.view.scene.image;
        let attributes = Window::default_attributes()
            .with_title("proof view")
            .with_inner_size(PhysicalSize::new(image.width, image.height))
            .with_resizable(true);
        let window = Rc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create the window")?,
        );
        let context = softbuffer::Context::new(window.clone())
            .map_err(|e| anyhow!("cannot draw into the window: {e}"))?;
        let surface = softbuffer::Surface::new(&context, window.clone())
            .map_err(|e| anyhow!("cannot draw into the window: {e}"))?;
        self.graphics = Some(Graphics { window, surface });
        Ok(())
    }

    /// Renders the view at the window's size and shows it.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let Some(graphics) = &mut self.graphics else {
            return Ok(());
        };
        let size = graphics.window.inner_size();
        let (Some(w), Some(h)) = (NonZeroU32::new(size.width), NonZeroU32::new(size.height)) else {
            return Ok(()); // minimised
        };
        self.view.set_size(size.width, size.height);
        // The geometry processor runs in the renderer's pool too, so --threads holds.
        let (rendered, setup) = self.renderer.render_with_setup(&self.view.scene);
        if self.frames == 0 {
            common::warn_skipped(&rendered.stats.geometry);
            common::warn_budget(&rendered.stats.budget);
        }
        let rgb = rendered.frame.to_rgb8(self.view.scene.image.encoding);
        present(&mut graphics.surface, w, h, &rgb)?;
        let shown = Shown {
            setup,
            frame: rendered.frame,
            rgb,
            stats: rendered.stats,
        };
        if let Some(old) = self.shown.replace(shown) {
            self.renderer.recycle(old.frame);
            self.renderer.recycle_setup(old.setup);
        }
        self.frames += 1;
        self.count_fps();
        if self.frame_limit == Some(self.frames) {
            event_loop.exit();
        }
        Ok(())
    }

    fn count_fps(&mut self) {
        self.fps_frames += 1;
        let elapsed = self.fps_since.elapsed().as_secs_f64();
        if elapsed >= FPS_WINDOW_S || self.frames == 1 {
            self.fps = self.fps_frames as f64 / elapsed.max(1e-9);
            self.fps_frames = 0;
            self.fps_since = Instant::now();
            self.update_title();
        }
    }

    fn update_title(&self) {
        let (Some(graphics), Some(shown)) = (&self.graphics, &self.shown) else {
            return;
        };
        graphics.window.set_title(&format!(
            // ASCII only: some window managers show the title as Latin-1.
            "proof view | {:.1} fps | {} triangles | mean list {:.2} | {}x{} | {}",
            self.fps,
            self.view.triangles(),
            shown.stats.mean_list_length,
            shown.frame.width,
            shown.frame.height,
            self.view.describe()
        ));
    }

    fn key(&mut self, event: &KeyEvent, event_loop: &ActiveEventLoop) {
        if event.state != ElementState::Pressed || event.repeat {
            return;
        }
        let name = match &event.logical_key {
            Key::Character(s) => s.to_lowercase(),
            Key::Named(NamedKey::Escape) => "q".to_string(),
            _ => return,
        };
        let message = match name.as_str() {
            "q" => {
                event_loop.exit();
                return;
            }
            "h" => {
                eprint!("{CONTROLS}");
                return;
            }
            "r" => {
                self.view.reset_camera();
                "camera reset".to_string()
            }
            "s" => self.view.next_shading(),
            "n" => self.view.toggle_normalize(),
            "f" => self.view.next_filter(),
            "c" => self.view.next_classifier(),
            "t" => match self.model_under_cursor() {
                Some(model) => self.view.toggle_see_through(model),
                None => "T: no model under the cursor".to_string(),
            },
            "a" => self.view.toggle_all_see_through(),
            "w" => self.view.toggle_wireframe(),
            "i" => self.view.toggle_intersection_aa(),
            "p" => self.view.toggle_shading_position(),
            "b" => self.view.toggle_back_faces(),
            _ => return,
        };
        eprintln!("proof view: {message}");
        self.update_title();
    }

    /// The own model of the closest entry at the cursor that covers the subpixel under it.
    fn model_under_cursor(&self) -> Option<usize> {
        let (shown, cursor) = (self.shown.as_ref()?, self.cursor?);
        let (i, j) = pixel_at(&shown.frame, cursor)?;
        // The subpixel under the cursor: 8 per pixel side.
        let a = ((cursor.x.fract()) * 8.0) as u32;
        let b = ((cursor.y.fract()) * 8.0) as u32;
        let list = pixel_list(&shown.setup, i as i32, j as i32);
        let hit = list
            .iter()
            .find(|e| entry_mask(&shown.setup, e).contains(a.min(7), b.min(7)))?;
        let model = shown.setup.luts.objects[hit.object.0 as usize].model as usize;
        self.view.own_model(model)
    }

    /// A click: the pixel's list to stdout.
    fn pick(&self, at: PhysicalPosition<f64>) {
        let Some(shown) = &self.shown else {
            return;
        };
        if let Some((x, y)) = pixel_at(&shown.frame, at) {
            let text = super::pick::report(&shown.setup, &self.view.scene, &shown.frame, x, y);
            use std::io::Write as _;
            let mut stdout = std::io::stdout().lock();
            let _ = writeln!(stdout, "{text}");
            let _ = stdout.flush();
        }
    }

    fn mouse_button(&mut self, button: MouseButton, state: ElementState) {
        let kind = match button {
            MouseButton::Left => DragKind::Orbit,
            MouseButton::Right | MouseButton::Middle => DragKind::Pan,
            _ => return,
        };
        match state {
            ElementState::Pressed => {
                if let Some(at) = self.cursor {
                    self.drag = Some(Drag {
                        kind,
                        last: at,
                        moved: false,
                    });
                }
            }
            ElementState::Released => {
                let Some(drag) = self.drag.take_if(|d| d.kind == kind) else {
                    return;
                };
                if kind == DragKind::Orbit && !drag.moved {
                    if let Some(at) = self.cursor {
                        self.pick(at);
                    }
                }
            }
        }
    }

    fn cursor_moved(&mut self, at: PhysicalPosition<f64>) {
        self.cursor = Some(at);
        let Some(drag) = &mut self.drag else {
            return;
        };
        let (dx, dy) = (at.x - drag.last.x, at.y - drag.last.y);
        if !drag.moved && dx.hypot(dy) < CLICK_SLOP {
            return;
        }
        drag.moved = true;
        drag.last = at;
        match drag.kind {
            DragKind::Orbit => self.view.orbit(dx as f32, dy as f32),
            DragKind::Pan => self.view.pan(dx as f32, dy as f32),
        }
    }

    fn wheel(&mut self, delta: MouseScrollDelta) {
        let lines = match delta {
            MouseScrollDelta::LineDelta(_, y) => y,
            // Touchpads: about one line per 40 pixels.
            MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
        };
        self.view.zoom(lines);
    }

    /// After the event loop: the screenshot, or the error that ended the loop.
    fn finish(mut self) -> Result<()> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(path) = &self.screenshot {
            let shown = self
                .shown
                .as_ref()
                .context("no frame was shown, so there is no screenshot")?;
            let png = proof::frame::encode_png(shown.frame.width, shown.frame.height, &shown.rgb)?;
            proof::frame::write_atomically(path, &png)
                .with_context(|| format!("{}: cannot write the screenshot", path.display()))?;
            eprintln!(
                "proof view: frame {} ({}x{}) -> {}",
                self.frames,
                shown.frame.width,
                shown.frame.height,
                path.display()
            );
        }
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }
}

/// The frame-buffer pixel under a window position, if inside.
fn pixel_at(frame: &FrameBuffer, at: PhysicalPosition<f64>) -> Option<(u32, u32)> {
    let (x, y) = (at.x.floor(), at.y.floor());
    (x >= 0.0 && y >= 0.0 && x < frame.width as f64 && y < frame.height as f64)
        .then_some((x as u32, y as u32))
}

/// Copies 8-bit RGB into the window (softbuffer's `0x00RRGGBB`) and presents it.
fn present(
    surface: &mut softbuffer::Surface<Rc<Window>, Rc<Window>>,
    w: NonZeroU32,
    h: NonZeroU32,
    rgb: &[u8],
) -> Result<()> {
    surface
        .resize(w, h)
        .map_err(|e| anyhow!("cannot resize the window's buffer: {e}"))?;
    let mut buffer = surface
        .buffer_mut()
        .map_err(|e| anyhow!("cannot draw into the window: {e}"))?;
    for (dst, p) in buffer.iter_mut().zip(rgb.chunks_exact(3)) {
        *dst = u32::from(p[0]) << 16 | u32::from(p[1]) << 8 | u32::from(p[2]);
    }
    buffer
        .present()
        .map_err(|e| anyhow!("cannot show the frame: {e}"))
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.graphics.is_none() {
            if let Err(e) = self.open_window(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::KeyboardInput { event, .. } => self.key(&event, event_loop),
            WindowEvent::CursorMoved { position, .. } => self.cursor_moved(position),
            WindowEvent::CursorLeft { .. } => self.cursor = None,
            WindowEvent::MouseInput { state, button, .. } => self.mouse_button(button, state),
            WindowEvent::MouseWheel { delta, .. } => self.wheel(delta),
            _ => {}
        }
    }

    /// Continuous rendering: as soon as the events are handled, the next frame.
    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(graphics) = &self.graphics {
            graphics.window.request_redraw();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proof::scene::default_scene;

    #[test]
    fn the_first_frame_is_the_loaded_scene() {
        let scene = default_scene();
        let mut view = View::new(scene.clone());
        view.set_size(scene.image.width, scene.image.height);
        assert_eq!(view.scene, scene);
    }

    #[test]
    fn reset_restores_the_camera_exactly() {
        let scene = default_scene();
        let mut view = View::new(scene.clone());
        view.orbit(40.0, -25.0);
        view.pan(10.0, 3.0);
        view.zoom(2.5);
        assert_ne!(view.scene.camera, scene.camera);
        view.reset_camera();
        assert_eq!(view.scene.camera, scene.camera);
    }

    #[test]
    fn orbit_keeps_the_distance_and_never_crosses_the_pole() {
        let mut view = View::new(default_scene());
        let c0 = view.scene.camera.clone();
        let d0 = (c0.eye - c0.target).length();
        view.orbit(123.0, 0.0);
        let d1 = (view.scene.camera.eye - view.scene.camera.target).length();
        assert!((d0 - d1).abs() < 1e-3 * d0);
        view.orbit(0.0, 1e5);
        let c = &view.scene.camera;
        let polar = (c.eye - c.target).angle_between(c.up);
        assert!(
            polar > 0.005 && polar < std::f32::consts::PI - 0.005,
            "{polar}"
        );
    }

    #[test]
    fn zoom_slides_the_depth_range_with_the_eye() {
        let mut view = View::new(default_scene());
        let c0 = view.scene.camera.clone();
        view.zoom(3.0);
        let c = &view.scene.camera;
        let moved = (c0.eye - c0.target).length() - (c.eye - c.target).length();
        assert!(moved > 0.0);
        assert!((c0.near - c.near - moved).abs() < 1e-3 || c.near == c0.near * 0.02);
        assert!((c0.far - c.far - moved).abs() < 1e-3);
    }

    #[test]
    fn keys_cycle_every_option() {
        let mut view = View::new(default_scene());
        let s0 = view.scene.shading.model;
        for _ in 0..ShadingModel::ALL.len() {
            view.next_shading();
        }
        assert_eq!(view.scene.shading.model, s0);
        view.next_shading();
        assert_ne!(view.scene.shading.model, s0);
        let f0 = view.scene.filter;
        view.next_filter();
        assert_ne!(view.scene.filter, f0);
        let c0 = view.scene.classifier;
        view.next_classifier();
        assert_ne!(view.scene.classifier, c0);
        let n0 = view.scene.shading.normalize;
        view.toggle_normalize();
        assert_ne!(view.scene.shading.normalize, n0);
        view.toggle_back_faces();
        assert!(view.scene.models.iter().all(|m| m.cull_back_faces));
        assert!(view.describe().ends_with(", back faces culled"));
        view.toggle_back_faces();
        assert!(view.scene.models.iter().all(|m| !m.cull_back_faces));
    }

    #[test]
    fn transparency_toggles_and_restores() {
        let mut view = View::new(default_scene());
        assert_eq!(view.scene.models[0].material.opacity, 1.0);
        view.toggle_see_through(0);
        assert_eq!(view.scene.models[0].material.opacity, SEE_THROUGH);
        view.toggle_see_through(0);
        assert_eq!(view.scene.models[0].material.opacity, 1.0);
        view.toggle_all_see_through();
        assert_eq!(view.scene.models[0].material.opacity, SEE_THROUGH);
        view.toggle_all_see_through();
        assert_eq!(view.scene.models[0].material.opacity, 1.0);
    }

    #[test]
    fn wireframe_has_each_edge_once_and_goes_away() {
        let mut view = View::new(default_scene());
        let own = view.scene.models.len();
        view.toggle_wireframe();
        assert_eq!(view.scene.models.len(), own + 1);
        let wire = &view.scene.models[own];
        assert!(wire.mesh.triangles.is_empty());
        let mut edges = wire.mesh.lines.clone();
        edges.sort_unstable();
        edges.dedup();
        assert_eq!(edges.len(), wire.mesh.lines.len());
        // A closed-ish mesh: about 1.5 edges per triangle.
        let tris = view.triangles();
        assert!(edges.len() > tris && edges.len() <= 3 * tris);
        assert_eq!(view.own_model(own), Some(0));
        view.toggle_wireframe();
        assert_eq!(view.scene.models.len(), own);
    }
}
