//! The geometry processor (§3.1; outside the paper's scope, but every frame needs one).
//!
//! In: a [`Scene`], and the buffers an earlier frame was set up in ([`GeometryBuffers`]).
//! Out: a [`FrameSetup`] — the registers of one object processor per object (primitive),
//! the LUTs, and the shading context. Steps, per primitive: model and
//! view-projection transform, clipping against the near and far planes and a guard band,
//! the divide by `w` and the viewport, snapping to the fixed-point grid, vertex shading
//! for the Gouraud and flat algorithms, and the primitive processor's setup. Primitives
//! with non-finite coordinates, or with no area on the grid, are skipped and counted. Fast
//! Phong's per-triangle series are set up when first asked for ([`FrameSetup::fast_phong`]),
//! not here: a triangle whose entries are all hidden never needs them.
//!
//! Object ids follow the order of the scene's models and their primitives, and a clipped
//! primitive's pieces get consecutive ids, so the frame is the same whatever the thread
//! count (primitives are processed in parallel chunks and collected in order).

pub mod camera;
pub mod clip;
pub mod lut;

use glam::{DMat3, DMat4, DVec3, DVec4, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::opp::fixed::{doubled_area, FixedPoint, MAX_COORD, PIXEL};
use crate::opp::primitive::{
    ObjectSetup, PixelRect, PrimitiveKind, PrimitiveProcessor, ScreenVertex, TrianglePrimitive,
    VectorPrimitive,
};
use crate::opp::ObjectId;
use crate::scene::{ClassifierKind, FilterKind, Material, Model, PowerMode, Scene, ShadingModel};
use crate::shade::fast_phong::{FastPhongSetup, FastPhongSetups};
use crate::shade::power::Power;
use crate::shade::{illuminate_all, ShadingContext};
use crate::vector_unit::{Lanes3, VectorUnit};
use clip::ClipVertex;
use lut::{AttrKind, Luts, ObjectLut};

/// Everything the pixel stages need for one frame.
#[derive(Clone, Debug)]
pub struct FrameSetup {
    pub width: u32,
    pub height: u32,
    pub background: Vec3,
    pub filter: FilterKind,
    /// Visibility per subpixel from the depth planes (see `Scene::intersection_aa`).
    pub intersection_aa: bool,
    pub classifier: ClassifierKind,
    /// One per object, indexed by `ObjectId`.
    pub objects: Vec<ObjectSetup>,
    pub luts: Luts,
    pub shading: ShadingContext,
    pub stats: GeometryStats,
    /// Fast Phong's per-triangle coefficients, made when first asked for
    /// ([`FrameSetup::fast_phong`]); empty when the frame is shaded otherwise.
    pub fast_phong: FastPhongSetups,
}

impl FrameSetup {
    /// The screen as a pixel rectangle.
    pub fn screen(&self) -> PixelRect {
        PixelRect {
            x0: 0,
            y0: 0,
            x1: self.width as i32,
            y1: self.height as i32,
        }
    }

    /// The coefficients a fast-Phong object's processor evaluates (§5.1): `None` unless the
    /// frame is shaded by fast Phong and `object` is a triangle. Made the first time any
    /// thread asks, as the geometry processor would make them.
    #[inline]
    pub fn fast_phong(&self, object: ObjectId) -> Option<&FastPhongSetup> {
        if !self.is_fast_phong(object) {
            return None;
        }
        let index = object.0 as usize;
        let (setup, material) = (&self.objects[index], self.luts.objects[index].material);
        let materials = &self.luts.materials;
        let made = self
            .fast_phong
            .get_or_set_up(index, setup, materials, material, &self.shading);
        Some(made)
    }

    /// Whether `object` is shaded by fast Phong: the frame is, and the object is a triangle
    /// (vectors are drawn in their colour). Asks nothing of the object in other frames.
    #[inline]
    pub fn is_fast_phong(&self, object: ObjectId) -> bool {
        !self.fast_phong.is_empty()
            && self.objects[object.0 as usize].kind == PrimitiveKind::Triangle
    }
}

/// What the geometry processor did with the scene's primitives.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct GeometryStats {
    /// Triangles and line segments in the scene.
    pub primitives: u64,
    /// Skipped: a vertex or normal is NaN or infinite, or so is its shaded colour.
    pub non_finite: u64,
    /// Skipped: no area on the fixed-point grid (collinear or coincident after snapping).
    pub degenerate: u64,
    /// Skipped: wholly outside the near/far planes, the guard band or the screen.
    pub culled: u64,
    /// Skipped: a triangle of a model that culls back faces, facing away from the viewer
    /// (every piece of it, if it was clipped), whether or not it is also off the screen.
    pub back_facing: u64,
    /// Primitives that crossed a clipping plane and were cut.
    pub clipped: u64,
    /// Skipped: the fixed-point grid or the `f32` planes cannot represent it (a vertex that
    /// does not snap within ±`MAX_COORD` after clipping, a plane that overflows `f32` over
    /// the primitive's pixels, a vector wider than the grid). With the image sizes and widths
    /// the scene format accepts no vertex or vector lands here; only a Gouraud colour beyond
    /// ~2^77 (lights of absurd intensity) does. See docs/hardening-geometry.md.
    pub unrepresentable: u64,
    /// Objects handed to the object processor pipeline.
    pub objects: u64,
}

impl GeometryStats {
    fn add(&mut self, o: &GeometryStats) {
        self.primitives += o.primitives;
        self.non_finite += o.non_finite;
        self.degenerate += o.degenerate;
        self.culled += o.culled;
        self.back_facing += o.back_facing;
        self.clipped += o.clipped;
        self.unrepresentable += o.unrepresentable;
        self.objects += o.objects;
    }
}

/// Per-model constants of the transform.
struct ModelTransform {
    world_to_clip: DMat4,
    clip_to_screen: DMat4,
    model: DMat4,
    normal: DMat3,
    guard: f64,
    planes: clip::ClipPlanes,
    screen: PixelRect,
    /// The model's [`Model::cull_back_faces`].
    cull_back_faces: bool,
}

impl ModelTransform {
    /// The frame's transforms and clipping, for a model placed as the world is.
    fn of_frame(scene: &Scene) -> ModelTransform {
        let (w, h) = (scene.image.width, scene.image.height);
        let guard = guard_band(w, h);
        let (near_w, far_w) = camera::clip_w_near_far(&scene.camera);
        ModelTransform {
            world_to_clip: camera::world_to_clip(&scene.camera, w, h),
            clip_to_screen: camera::viewport(w, h),
            model: DMat4::IDENTITY,
            normal: DMat3::IDENTITY,
            guard,
            planes: clip::ClipPlanes {
                guard,
                near_w,
                far_w,
            },
            screen: PixelRect {
                x0: 0,
                y0: 0,
                x1: w as i32,
                y1: h as i32,
            },
            cull_back_faces: false,
        }
    }

    /// The frame's transforms and clipping for `model`.
    fn of_model(&self, model: &Model) -> ModelTransform {
        let transform = model.transform.as_dmat4();
        ModelTransform {
            model: transform,
            normal: DMat3::from_mat4(transform).inverse().transpose(),
            cull_back_faces: model.cull_back_faces,
            ..*self
        }
    }
}

/// The widest vector the grid holds: its side lines' offsets `width/2 · |D|` (with
/// `|D| < 2^24.5` units) stay below 2^47, and its corners within ±(`MAX_COORD` + 2^22) units,
/// so its edge arithmetic has the triangle's headroom. The scene format allows 1024.
pub const MAX_VECTOR_WIDTH_PX: f32 = (MAX_COORD / PIXEL) as f32;

/// The guard band: clipping keeps `|x|, |y| ≤ guard·w` in clip space.
///
/// The bound that makes every clipped vertex representable: a vertex inside the band is at
/// NDC `|x| ≤ guard`, i.e. at screen `x ∈ [−(guard − 1)·W/2, (guard + 1)·W/2]`, and likewise
/// in y. With `guard = min(64, 2·M/max(W, H) − 2)`, `M = MAX_COORD/PIXEL = 2^15` pixels,
/// `(guard + 1)·max(W, H)/2 ≤ M − max(W, H)/2` for every size the scene format allows
/// (1 to 16 384): a margin of at least 1/3 of the range (W = 16 384: guard 2, 24 576 of
/// 32 768 pixels), against which the clipper's rounding (relative 2⁻⁵², clip.rs) is
/// nothing. So every vertex out of the clipper snaps within ±`MAX_COORD`; only a library
/// caller's image wider than 32 768 pixels (where the guard is clamped to 1) has vertices
/// that do not, and those primitives are counted as `unrepresentable`.
fn guard_band(w: u32, h: u32) -> f64 {
    let max_px = (MAX_COORD / PIXEL) as f64;
    (2.0 * max_px / w.max(h) as f64 - 2.0).clamp(1.0, 64.0)
}

/// Primitives per parallel work item: big enough to amortise scheduling.
const CHUNK: usize = 2048;

/// Runs the geometry processor over the whole scene.
pub fn geometry_processor(scene: &Scene) -> FrameSetup {
    geometry_processor_into(scene, &mut GeometryBuffers::default())
}

/// The buffers a frame's geometry processor sets up in, handed on from frame to frame
/// ([`GeometryBuffers::recycle`]), so that once they have grown a frame allocates none of
/// them. A big scene's setup (190 MB for a million triangles) is beyond what the allocator
/// keeps between frames, and would be mapped afresh and paid in page faults every frame;
/// smaller ones cost the allocator itself: on two threads the fine teapot's screen
/// vertices (330 kB), allocated afresh, took 0.16 ms in about a third of the frames
/// against 0.01 ms reused (the geometry stage's mean 0.56–0.77 → 0.55–0.60 ms a frame in
/// four alternated rounds).
#[derive(Default)]
pub struct GeometryBuffers {
    /// The objects of a frame set up before, or none: each slot is overwritten.
    objects: Vec<ObjectSetup>,
    /// That frame's rows of the objects' LUT ([`Luts::objects`]).
    lut_rows: Vec<ObjectLut>,
    /// The vertex pass's screen vertices, scratch for each model in turn.
    screen: Vec<Option<ScreenVertex>>,
}

impl GeometryBuffers {
    /// Takes back the buffers `setup` was set up in, for the next frame.
    pub fn recycle(&mut self, setup: FrameSetup) {
        self.objects = setup.objects;
        self.lut_rows = setup.luts.objects;
    }
}

/// [`geometry_processor`], set up in `buffers` (a previous frame's, or empty), whose objects
/// and LUT rows the frame takes and whose vertex buffer it leaves there. Each parallel chunk
/// of triangles writes its objects straight into its own slots of the objects, so in the
/// common case (every triangle one object) no object is moved after it is set up.
pub fn geometry_processor_into(scene: &Scene, buffers: &mut GeometryBuffers) -> FrameSetup {
    let (w, h) = (scene.image.width, scene.image.height);
    let frame = ModelTransform::of_frame(scene);
    let shading = ShadingContext::new(scene, frame.clip_to_screen * frame.world_to_clip);

    let mut luts = Luts::default();
    luts.objects = std::mem::take(&mut buffers.lut_rows);
    luts.objects.clear();
    let mut stats = GeometryStats::default();
    // The objects so far, in model and primitive order; the slots past `count` hold the
    // previous frame's objects (or vacant ones), each to be overwritten or dropped.
    let mut count = 0;
    // Room for a slot per primitive of every model at once: objects are aligned to their
    // cache lines, and a buffer of over-aligned values cannot grow in place, so growing it
    // model by model copied it each time and held the old copy beside the new (the
    // million-triangle field's peak memory was 257 MiB with unaligned objects, 277 MiB
    // with aligned ones growing model by model, 194 MiB reserved at once).
    let primitives: usize = scene
        .models
        .iter()
        .map(|m| m.mesh.triangles.len() + m.mesh.lines.len())
        .sum();
    let slots = buffers.objects.len();
    buffers.objects.reserve(primitives.saturating_sub(slots));
    for (index, model) in scene.models.iter().enumerate() {
        let material = model.material.clone();
        luts.powers.push(match scene.shading.power {
            PowerMode::Exact => Power::Exact,
            PowerMode::Table(n) => Power::table(material.m, n),
        });
        luts.materials.push(material);
        let transform = frame.of_model(model);
        let ids = ModelIds {
            material: index as u32,
            model: index as u32,
            opaque: model.material.opacity >= 1.0,
        };
        let power = &luts.powers[index];
        let placed = model_objects(scene, model, &shading, power, &transform, buffers, count);
        stats.add(&placed.stats);
        let row = |attr| ObjectLut {
            material: ids.material,
            model: ids.model,
            attr,
            opaque: ids.opaque,
        };
        count += placed.triangles;
        luts.objects.resize(count, row(placed.kind));
        count += placed.vectors;
        luts.objects.resize(count, row(AttrKind::Colour));
    }
    let mut objects = std::mem::take(&mut buffers.objects);
    objects.truncate(count);
    luts.note_opacity();
    stats.objects = count as u64;
    let fast_phong = if scene.shading.model == ShadingModel::FastPhong {
        FastPhongSetups::new(count, &luts.powers)
    } else {
        FastPhongSetups::default()
    };
    FrameSetup {
        width: w,
        height: h,
        background: scene.image.background,
        filter: scene.filter,
        intersection_aa: scene.intersection_aa,
        classifier: scene.classifier,
        objects,
        luts,
        shading,
        stats,
        fast_phong,
    }
}

#[derive(Clone, Copy)]
struct ModelIds {
    material: u32,
    model: u32,
    opaque: bool,
}

/// What [`model_objects`] placed: how many objects of each kind, what their attribute is,
/// and the model's statistics.
struct Placed {
    triangles: usize,
    vectors: usize,
    kind: AttrKind,
    stats: GeometryStats,
}

/// All objects of one model, in primitive order, written into the buffers' objects from
/// index `base`: the triangles' as parallel chunks (see [`ChunkSlots`]), then the vectors'.
fn model_objects(
    scene: &Scene,
    model: &Model,
    ctx: &ShadingContext,
    power: &Power,
    t: &ModelTransform,
    buffers: &mut GeometryBuffers,
    base: usize,
) -> Placed {
    let (objects, screen) = (&mut buffers.objects, &mut buffers.screen);
    let mesh = &model.mesh;
    // Scene files fill in smooth normals when they load a mesh without them.
    let model_normals: std::borrow::Cow<[Vec3]> = match &mesh.normals {
        Some(normals) => normals.into(),
        None => mesh.smooth_normals().into(),
    };
    // Vertices are shared by several triangles: transform, light and project each once.
    // Beside them, each one's screen vertex where a triangle of such corners needs nothing
    // else (see `ready`): the common case reads these 40 bytes, not the whole vertex.
    let vertex_of = |i: u32| {
        let i = i as usize;
        Vertex::new(scene, model, t, mesh.positions[i], model_normals[i])
    };
    // Gouraud colours are lit per vertex and flat colours per triangle from its corners, so
    // those models keep every vertex. The others need a whole vertex only for a triangle
    // that is clipped or skipped, and set up its corners again (the same function of the
    // same inputs): the vertices are not written at all, 120 bytes each, which nearly every
    // triangle would never read (4 MB a bunny frame).
    let flat = scene.shading.model == ShadingModel::Flat;
    let keep_vertices = flat || scene.shading.model == ShadingModel::Gouraud;
    let mut vertices = Vec::new();
    if keep_vertices {
        mesh.positions
            .par_iter()
            .zip(model_normals.par_iter())
            .map(|(p, n)| {
                let v = Vertex::new(scene, model, t, *p, *n);
                let ready = v.ready();
                (v, ready)
            })
            .unzip_into_vecs(&mut vertices, screen);
    } else {
        // Every vertex is written below: what the buffer held stays only until then.
        screen.resize(mesh.positions.len(), None);
        let unit = VectorUnit::best();
        screen
            .par_chunks_mut(VERTEX_RUN)
            .zip(mesh.positions.par_chunks(VERTEX_RUN))
            .zip(model_normals.par_chunks(VERTEX_RUN))
            .for_each(|((out, positions), normals)| {
                let run = VertexRun {
                    scene,
                    model,
                    t,
                    positions,
                    normals,
                };
                screen_vertices_on(unit, run, out)
            });
    }
    if scene.shading.model == ShadingModel::Gouraud {
        light_vertices(ctx, &model.material, power, &mut vertices, screen);
    }
    let kept = keep_vertices.then_some(&vertices[..]);
    let kind = if scene.shading.model == ShadingModel::Phong {
        AttrKind::Normal
    } else {
        AttrKind::Colour
    };

    // A slot per triangle, so that in the common case (one object per triangle) every
    // object is written once, into its place, and nothing is moved afterwards.
    let triangles = &mesh.triangles;
    reserve_slots(objects, base + triangles.len());
    let chunks: Vec<ChunkOutput> = objects[base..base + triangles.len()]
        .par_chunks_mut(CHUNK)
        .zip(triangles.par_chunks(CHUNK))
        .map(|(slots, chunk)| {
            let mut sink = ChunkSlots::new(slots);
            let mut stats = GeometryStats::default();
            let mut scratch = ClipScratch::default();
            // Flat colours, lit a batch at a time before the triangles are set up.
            let mut flat_colours = Vec::new();
            if flat {
                let points: Vec<(Vec3, Vec3)> = chunk
                    .iter()
                    .map(|tri| flat_point(tri.map(|i| &vertices[i as usize])))
                    .collect();
                illuminate_all(ctx, &model.material, power, &points, &mut flat_colours);
            }
            for (n, tri) in chunk.iter().enumerate() {
                stats.primitives += 1;
                if let [Some(a), Some(b), Some(c)] = tri.map(|i| screen[i as usize]) {
                    if !flat {
                        emit_screen_triangle(t, &[a, b, c], &mut stats, &mut sink);
                        continue;
                    }
                    // Flat shading lights the triangle first: not one that is culled.
                    if t.cull_back_faces
                        && faces_away(&TrianglePrimitive {
                            vertices: [a, b, c],
                        })
                    {
                        stats.back_facing += 1;
                        continue;
                    }
                }
                let mut again = None;
                let corners = corners(kept, *tri, vertex_of, &mut again);
                let Some(attrs) = triangle_attrs(corners, flat_colours.get(n).copied()) else {
                    stats.non_finite += 1;
                    continue;
                };
                match corners.map(|v| v.screen) {
                    // On the grid, nothing to clip: flat shading's triangles (the others took
                    // the path above). Their corners carry the triangle's colour.
                    [Some(a), Some(b), Some(c)] => {
                        let mut screen = [a, b, c];
                        for (v, attr) in screen.iter_mut().zip(&attrs) {
                            v.attr = attr.map(|x| x as f32);
                        }
                        emit_screen_triangle(t, &screen, &mut stats, &mut sink);
                    }
                    _ => emit_triangle(
                        t,
                        corners.map(|v| v.world),
                        attrs,
                        &mut scratch,
                        &mut stats,
                        &mut sink,
                    ),
                }
            }
            sink.finish(stats)
        })
        .collect();
    let mut stats = GeometryStats::default();
    for chunk in &chunks {
        stats.add(&chunk.stats);
    }
    let end = settle_chunks(objects, base, chunks);
    let triangles = end - base;

    // Vectors are drawn in the model's colour, unshaded: they have no surface normal.
    let mut vectors = 0;
    let kd = model.material.kd.as_dvec3().to_array();
    for seg in &mesh.lines {
        stats.primitives += 1;
        let ends = seg.map(|i| world_position(t, mesh.positions[i as usize]));
        if !ends.iter().all(|p| p.is_finite()) {
            stats.non_finite += 1;
            continue;
        }
        emit_vector(t, ends, kd, model.width_px, &mut stats, |setup| {
            put(objects, end + vectors, setup);
            vectors += 1;
        });
    }
    Placed {
        triangles,
        vectors,
        kind,
        stats,
    }
}

/// Makes `objects` at least `len` long, with vacant slots (in parallel: a big scene's first
/// frame writes hundreds of megabytes here).
fn reserve_slots(objects: &mut Vec<ObjectSetup>, len: usize) {
    if objects.len() < len {
        let missing = len - objects.len();
        objects.par_extend((0..missing).into_par_iter().map(|_| ObjectSetup::vacant()));
    }
}

/// Writes `setup` at `index`, which is at most `objects.len()`.
fn put(objects: &mut Vec<ObjectSetup>, index: usize, setup: ObjectSetup) {
    match objects.get_mut(index) {
        Some(slot) => *slot = setup,
        None => objects.push(setup),
    }
}

/// How many slots ahead of the one it writes a chunk fetches one into the cache. On the
/// Zen 5, bunny, one thread, 8 alternating rounds: the geometry processor 2.29 ms a frame
/// (median) with 4, 2.18 ms with 12 (the fine teapot's 0.51 and 0.50).
const SLOTS_AHEAD: usize = 12;

/// Where one chunk of triangles sets up its objects, in place, so that an object is
/// written once and never moved: its own slots (one per triangle) in order, from the
/// first; if it has more objects than triangles (clipping cut some into several pieces,
/// more than it skipped), the rest go to an overflow list, in order.
struct ChunkSlots<'a> {
    slots: &'a mut [ObjectSetup],
    filled: usize,
    /// The overflowing objects, the first `kept` of them; one more may be a spare slot.
    overflow: Vec<ObjectSetup>,
    kept: usize,
}

/// A chunk's outcome once its slots are given back: its objects are the first `filled` of
/// its `slots`, then `overflow`.
struct ChunkOutput {
    slots: usize,
    filled: usize,
    overflow: Vec<ObjectSetup>,
    stats: GeometryStats,
}

impl<'a> ChunkSlots<'a> {
    fn new(slots: &'a mut [ObjectSetup]) -> ChunkSlots<'a> {
        ChunkSlots {
            slots,
            filled: 0,
            overflow: Vec::new(),
            kept: 0,
        }
    }

    fn finish(mut self, stats: GeometryStats) -> ChunkOutput {
        self.overflow.truncate(self.kept);
        ChunkOutput {
            slots: self.slots.len(),
            filled: self.filled,
            overflow: self.overflow,
            stats,
        }
    }
}

impl ChunkSlots<'_> {
    /// The slot the next object is set up in (whatever it holds is overwritten).
    fn slot(&mut self) -> &mut ObjectSetup {
        if self.filled < self.slots.len() {
            // The slots are last frame's objects, long out of the cache: fetch a later one
            // while this one is written.
            if let Some(ahead) = self.slots.get(self.filled + SLOTS_AHEAD) {
                ahead.prefetch();
            }
            return &mut self.slots[self.filled];
        }
        if self.overflow.len() == self.kept {
            self.overflow.push(ObjectSetup::vacant());
        }
        &mut self.overflow[self.kept]
    }

    /// Keeps the object just set up in [`ChunkSlots::slot`]; the next goes to a new slot.
    fn keep(&mut self) {
        if self.filled < self.slots.len() {
            self.filled += 1;
        } else {
            self.kept += 1;
        }
    }
}

/// Closes up the chunks' objects, written from `base` on, so they follow each other in
/// order; returns the index past the last. Nothing moves when every chunk filled exactly
/// its slots, the common case. When some skipped triangles, the later chunks' objects move
/// down over the unused slots; only when one overflowed are the model's objects rebuilt
/// (cut polygons more than skipped triangles in some chunk: a few big clipped triangles).
fn settle_chunks(objects: &mut Vec<ObjectSetup>, base: usize, chunks: Vec<ChunkOutput>) -> usize {
    if chunks.iter().any(|c| !c.overflow.is_empty()) {
        return rebuild_chunks(objects, base, chunks);
    }
    let (mut from, mut to) = (base, base);
    for chunk in &chunks {
        if from != to {
            for k in 0..chunk.filled {
                // What is at `to` is spent: a slot left unused, or an object moved already.
                objects.swap(to + k, from + k);
            }
        }
        to += chunk.filled;
        from += chunk.slots;
    }
    to
}

/// [`settle_chunks`] when some chunk overflowed: its objects, and the later chunks', do not
/// fit below the next chunk's slots, so the model's objects are moved out and back in order.
fn rebuild_chunks(objects: &mut Vec<ObjectSetup>, base: usize, chunks: Vec<ChunkOutput>) -> usize {
    let mut written = objects.split_off(base).into_iter();
    for chunk in chunks {
        objects.extend(written.by_ref().take(chunk.filled));
        written
            .by_ref()
            .take(chunk.slots - chunk.filled)
            .for_each(drop);
        objects.extend(chunk.overflow);
    }
    objects.len()
}

/// A mesh vertex after the per-vertex work: world position and normal, the attribute the
/// shading algorithm interpolates, and — when it lies inside every clipping plane — its
/// snapped screen position.
struct Vertex {
    world: DVec3,
    normal: DVec3,
    /// Both `world` and `normal` are finite.
    finite: bool,
    /// `attr` is finite in `f32` (the vertex's share of [`triangle_attrs`]' test).
    attr_finite: bool,
    /// Per-vertex attribute (normal, Gouraud colour or `k_d`), as the clipper carries it.
    attr: [f64; 3],
    screen: Option<ScreenVertex>,
}

impl Vertex {
    /// The screen vertex, if the vertex is on the grid and a triangle of such corners goes
    /// to its primitive processor as they are: its position and normal finite, its
    /// attribute finite in `f32` (what [`triangle_attrs`] asks of every corner outside
    /// flat shading), so that such a triangle is neither skipped nor clipped.
    fn ready(&self) -> Option<ScreenVertex> {
        self.screen.filter(|_| self.finite && self.attr_finite)
    }

    /// The vertex of model position `p` and normal `n`. Its Gouraud colour is lit
    /// afterwards, a batch of vertices at a time ([`light_vertices`]); until then, as flat
    /// shading's vertices and non-finite ones, it carries black.
    // Inlined into the vertex pass, for the same reason as `emit_screen_triangle`.
    #[inline(always)]
    fn new(scene: &Scene, model: &Model, t: &ModelTransform, p: Vec3, n: Vec3) -> Vertex {
        let world = world_position(t, p);
        let normal = world_normal(t, n);
        let attr = vertex_attr(scene, model, normal);
        let clip = to_clip(t, world, attr);
        let screen = if on_grid_side(t, world, &clip) {
            to_screen(t, &clip)
        } else {
            None
        };
        let (finite, attr_finite) = finiteness(world, normal, &attr);
        Vertex {
            world,
            normal,
            finite,
            attr_finite,
            attr,
            screen,
        }
    }
}

/// A model position in the world.
#[inline(always)]
fn world_position(t: &ModelTransform, p: Vec3) -> DVec3 {
    t.model.transform_point3(p.as_dvec3())
}

/// A model normal in the world, of unit length (zero where it has no direction).
#[inline(always)]
fn world_normal(t: &ModelTransform, n: Vec3) -> DVec3 {
    (t.normal * n.as_dvec3()).normalize_or_zero()
}

/// The attribute a vertex of unit normal `normal` carries into the primitive's planes.
#[inline(always)]
fn vertex_attr(scene: &Scene, model: &Model, normal: DVec3) -> [f64; 3] {
    match scene.shading.model {
        ShadingModel::Phong | ShadingModel::FastPhong => normal.to_array(),
        ShadingModel::Unlit => model.material.kd.as_dvec3().to_array(),
        // Flat colours are per triangle; a non-finite vertex is never used.
        _ => [0.0; 3],
    }
}

/// What [`Vertex::ready`] asks of a vertex besides being on the grid: whether its position
/// and normal are finite, and whether its attribute is finite in `f32`.
#[inline(always)]
fn finiteness(world: DVec3, normal: DVec3, attr: &[f64; 3]) -> (bool, bool) {
    (world.is_finite() && normal.is_finite(), f32_finite(attr))
}

/// Whether a vertex at `world` (clip-space `clip`) is inside every clipping plane.
#[inline(always)]
fn on_grid_side(t: &ModelTransform, world: DVec3, clip: &ClipVertex) -> bool {
    world.is_finite() && clip::all_inside(std::slice::from_ref(clip), t.guard)
}

/// Vertices per block of [`screen_vertices_on`]: a 512-bit register of `f64`s per
/// coordinate.
const VERTEX_LANES: usize = 8;

/// Vertices per parallel task of the vertex pass.
const VERTEX_RUN: usize = 1024;

/// A run of a model's vertices, and what the vertex pass needs to set them up.
#[derive(Clone, Copy)]
struct VertexRun<'a> {
    scene: &'a Scene,
    model: &'a Model,
    t: &'a ModelTransform,
    positions: &'a [Vec3],
    /// As many as `positions`.
    normals: &'a [Vec3],
}

/// The vertex pass where no vertex is kept (every shading algorithm but Gouraud's and flat
/// shading): each vertex's [`Vertex::ready`] screen vertex into `out` (as long as the
/// run), [`VERTEX_LANES`] vertices at a time on `unit` (one the CPU has). Each step is a
/// loop over the lanes of a function [`Vertex::new`] calls, which the compiler vectorises;
/// every lane takes that function's operations in its order (Rust fuses no multiply and
/// add), so the same bits. The fine teapot's 8 258 vertices, one thread: 0.17 ms a frame
/// one by one, 0.13 in AVX2 lanes, 0.11 in AVX-512 ones (medians of 25 frames); the
/// geometry column of `proof bench` 0.88× on the teapot and 0.87× on the bunny
/// (alternated rounds).
fn screen_vertices_on(unit: VectorUnit, run: VertexRun, out: &mut [Option<ScreenVertex>]) {
    debug_assert!(run.positions.len() == run.normals.len() && run.normals.len() == out.len());
    #[cfg(not(target_arch = "x86_64"))]
    let _ = unit;
    #[cfg(target_arch = "x86_64")]
    if unit == VectorUnit::Avx512 && unit.is_available() {
        // SAFETY: `screen_vertices_avx512` requires AVX-512F alone, which the CPU has (just
        // asked).
        return unsafe { screen_vertices_avx512(run, out) };
    }
    screen_vertices(run, out)
}

/// [`screen_vertices_on`] compiled for 512-bit vectors: the same operations, in the same
/// order.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn screen_vertices_avx512(run: VertexRun, out: &mut [Option<ScreenVertex>]) {
    screen_vertices(run, out)
}

/// [`screen_vertices_on`] for the unit the build targets (inlined into each unit's copy).
#[inline(always)]
fn screen_vertices(run: VertexRun, out: &mut [Option<ScreenVertex>]) {
    for ((positions, normals), out) in run
        .positions
        .chunks(VERTEX_LANES)
        .zip(run.normals.chunks(VERTEX_LANES))
        .zip(out.chunks_mut(VERTEX_LANES))
    {
        let block = VertexRun {
            positions,
            normals,
            ..run
        };
        screen_block(block, out);
    }
}

/// [`screen_vertices`] of a run of up to [`VERTEX_LANES`] vertices (the last one stands in
/// for the missing ones).
// Each loop indexes several arrays by lane, the shape the compiler vectorises.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn screen_block(run: VertexRun, out: &mut [Option<ScreenVertex>]) {
    let VertexRun {
        scene,
        model,
        t,
        positions: p,
        normals: n,
    } = run;
    const L: usize = VERTEX_LANES;
    let last = p.len() - 1;
    let lanes = |v: &[Vec3]| {
        let mut a = Lanes3::<Vec3, L>::default();
        for k in 0..L {
            a.set(k, v[k.min(last)]);
        }
        a
    };
    let (p, n) = (lanes(p), lanes(n));
    let mut world = Lanes3::<DVec3, L>::default();
    for k in 0..L {
        world.set(k, world_position(t, p.get(k)));
    }
    let mut normal = Lanes3::<DVec3, L>::default();
    for k in 0..L {
        normal.set(k, world_normal(t, n.get(k)));
    }
    let mut attr = Lanes3::<DVec3, L>::default();
    for k in 0..L {
        attr.set(k, DVec3::from(vertex_attr(scene, model, normal.get(k))));
    }
    let at_attr = |k: usize| attr.get(k).to_array();
    let mut clip = [[0f64; L]; 4];
    for k in 0..L {
        let c = to_clip(t, world.get(k), at_attr(k)).clip;
        (clip[0][k], clip[1][k], clip[2][k], clip[3][k]) = (c.x, c.y, c.z, c.w);
    }
    let clip_at = |k: usize| ClipVertex {
        clip: DVec4::new(clip[0][k], clip[1][k], clip[2][k], clip[3][k]),
        attr: at_attr(k),
    };
    let mut ready = [false; L];
    for k in 0..L {
        let world = world.get(k);
        let (finite, attr_finite) = finiteness(world, normal.get(k), &at_attr(k));
        ready[k] = on_grid_side(t, world, &clip_at(k)) & finite & attr_finite;
    }
    let (mut fx, mut fy, mut depth) = ([0f64; L], [0f64; L], [0f32; L]);
    for k in 0..L {
        (fx[k], fy[k], depth[k]) = screen_point(t, &clip_at(k));
        ready[k] &= FixedPoint::fits(fx[k], fy[k]);
    }
    for (k, out) in out.iter_mut().enumerate() {
        *out = ready[k].then(|| screen_vertex((fx[k], fy[k], depth[k]), &at_attr(k)));
    }
}

/// The vertices of a triangle's corners: the `kept` ones, or when there are none kept, set
/// up again by `vertex_of` into `again`.
#[inline]
fn corners<'a>(
    kept: Option<&'a [Vertex]>,
    tri: [u32; 3],
    vertex_of: impl Fn(u32) -> Vertex,
    again: &'a mut Option<[Vertex; 3]>,
) -> [&'a Vertex; 3] {
    match kept {
        Some(kept) => tri.map(|i| &kept[i as usize]),
        None => again.insert(tri.map(vertex_of)).each_ref(),
    }
}

/// Gouraud shading's vertex colours: each finite vertex lit at its world position with its
/// normal, [`illuminate_all`] over runs of vertices (in parallel); the vertex's attribute,
/// its screen vertex's and whether it is ready follow.
fn light_vertices(
    ctx: &ShadingContext,
    material: &Material,
    power: &Power,
    vertices: &mut [Vertex],
    screen: &mut [Option<ScreenVertex>],
) {
    const RUN: usize = 1024;
    vertices
        .par_chunks_mut(RUN)
        .zip(screen.par_chunks_mut(RUN))
        .for_each(|(vertices, screen)| {
            let points: Vec<(Vec3, Vec3)> = vertices
                .iter()
                .map(|v| (v.world.as_vec3(), v.normal.as_vec3()))
                .collect();
            let mut colours = Vec::new();
            illuminate_all(ctx, material, power, &points, &mut colours);
            for ((v, ready), c) in vertices.iter_mut().zip(screen).zip(colours) {
                if v.finite {
                    v.attr = c.as_dvec3().to_array();
                    v.attr_finite = f32_finite(&v.attr);
                    if let Some(s) = &mut v.screen {
                        s.attr = v.attr.map(|a| a as f32);
                    }
                    *ready = v.ready();
                }
            }
        });
}

/// The corners' attributes of a triangle, or for flat shading its colour `flat` at each
/// corner; `None` if a corner or the colour is not finite.
fn triangle_attrs(v: [&Vertex; 3], flat: Option<Vec3>) -> Option<[[f64; 3]; 3]> {
    // The tests of the vertices are theirs, made once per vertex, not once per triangle.
    if !v.iter().all(|v| v.finite) {
        return None;
    }
    // A colour lit at a position beyond `f32` (a world coordinate near `f32::MAX` after the
    // model transform) is NaN or infinite: the triangle has no colour to interpolate.
    match flat {
        Some(c) => {
            let c = c.as_dvec3().to_array();
            f32_finite(&c).then_some([c; 3])
        }
        None => v.iter().all(|v| v.attr_finite).then(|| v.map(|v| v.attr)),
    }
}

/// Where flat shading lights a triangle: its centroid, with its face normal turned the way
/// the vertex normals point.
fn flat_point(v: [&Vertex; 3]) -> (Vec3, Vec3) {
    let (p, n) = (v.map(|v| v.world), v.map(|v| v.normal));
    let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    let face = if face.dot(n[0] + n[1] + n[2]) < 0.0 {
        -face
    } else {
        face
    };
    let centroid = (p[0] + p[1] + p[2]) / 3.0;
    (centroid.as_vec3(), face.as_vec3())
}

/// Whether every component is finite in `f32`.
fn f32_finite(a: &[f64; 3]) -> bool {
    a.iter().all(|&a| (a as f32).is_finite())
}

#[derive(Default)]
struct ClipScratch {
    polygon: Vec<ClipVertex>,
}

fn to_clip(t: &ModelTransform, p: DVec3, attr: [f64; 3]) -> ClipVertex {
    ClipVertex {
        clip: t.world_to_clip * DVec4::new(p.x, p.y, p.z, 1.0),
        attr,
    }
}

/// Clip-space vertex to a snapped screen vertex.
fn to_screen(t: &ModelTransform, v: &ClipVertex) -> Option<ScreenVertex> {
    let point = screen_point(t, v);
    FixedPoint::fits(point.0, point.1).then(|| screen_vertex(point, &v.attr))
}

/// The screen vertex of a [`screen_point`] that [`FixedPoint::fits`], and its attribute.
#[inline(always)]
fn screen_vertex((fx, fy, depth): (f64, f64, f32), attr: &[f64; 3]) -> ScreenVertex {
    ScreenVertex {
        pos: FixedPoint::from_grid_units(fx, fy),
        depth,
        attr: attr.map(|a| a as f32),
    }
}

/// [`to_screen`]'s arithmetic: the position in rounded grid units (to be checked with
/// [`FixedPoint::fits`]) and the depth.
#[inline(always)]
fn screen_point(t: &ModelTransform, v: &ClipVertex) -> (f64, f64, f32) {
    let ndc = v.clip.truncate() / v.clip.w;
    let s = t.clip_to_screen.transform_point3(ndc);
    let (fx, fy) = FixedPoint::grid_units(s.x, s.y);
    (fx, fy, s.z.clamp(0.0, 1.0) as f32)
}

/// Clips, projects and sets up one triangle, each resulting object in `sink`.
fn emit_triangle(
    t: &ModelTransform,
    corners: [DVec3; 3],
    attrs: [[f64; 3]; 3],
    scratch: &mut ClipScratch,
    stats: &mut GeometryStats,
    sink: &mut ChunkSlots,
) {
    let input = [0, 1, 2].map(|k| to_clip(t, corners[k], attrs[k]));
    let polygon: &[ClipVertex] = if clip::all_inside(&input, t.guard) {
        &input
    } else {
        stats.clipped += 1;
        clip::clip_polygon(&input, &t.planes, &mut scratch.polygon);
        &scratch.polygon
    };
    if polygon.len() < 3 {
        stats.culled += 1;
        return;
    }
    // After the guard band every vertex snaps (see `guard_band`); a vertex that does not
    // is a frame the grid cannot hold (an image wider than the scene format allows).
    let screen: Option<Vec<ScreenVertex>> = polygon.iter().map(|v| to_screen(t, v)).collect();
    let Some(screen) = screen else {
        stats.unrepresentable += 1;
        return;
    };
    emit_screen_triangle(t, &screen, stats, sink);
}

/// Sets up the triangles of a convex screen polygon (a fan from its first vertex, which
/// covers it exactly once), each in `sink`. Inlined, with the set-up it calls, into the
/// triangle loop: 0.5 % fewer instructions a frame (teapot, bunny).
#[inline(always)]
fn emit_screen_triangle(
    t: &ModelTransform,
    screen: &[ScreenVertex],
    stats: &mut GeometryStats,
    sink: &mut ChunkSlots,
) {
    let mut any = false;
    let mut unrepresentable = false;
    let mut facing_away = false;
    for k in 1..screen.len() - 1 {
        let primitive = TrianglePrimitive {
            vertices: [screen[0], screen[k], screen[k + 1]],
        };
        if t.cull_back_faces && faces_away(&primitive) {
            facing_away = true;
            continue;
        }
        let setup = sink.slot();
        match primitive.setup_into(setup) {
            Some(false) => unrepresentable = true,
            Some(true) if !setup.pixels.intersect(&t.screen).is_empty() => {
                sink.keep();
                any = true;
            }
            _ => {}
        }
    }
    if unrepresentable {
        // Counted even when other pieces of a clipped primitive were drawn: a part is lost.
        stats.unrepresentable += 1;
    } else if !any && facing_away {
        stats.back_facing += 1;
    } else if !any {
        // Distinguish "no area" from "not on screen" for the statistics.
        let area_free = (1..screen.len() - 1)
            .all(|k| doubled_area([screen[0].pos, screen[k].pos, screen[k + 1].pos]) == 0);
        if area_free {
            stats.degenerate += 1;
        } else {
            stats.culled += 1;
        }
    }
}

/// Whether a triangle faces away from the viewer: its corners run clockwise on the screen
/// (y down, so a positive doubled area), where the outside of a mesh wound as OpenGL
/// expects runs counter-clockwise. Snapped integer corners, so the test is exact; a
/// triangle with no area is left to the set-up, which counts it degenerate.
fn faces_away(t: &TrianglePrimitive) -> bool {
    doubled_area(t.vertices.map(|v| v.pos)) > 0
}

/// Clips, projects and sets up one vector.
fn emit_vector(
    t: &ModelTransform,
    ends: [DVec3; 2],
    colour: [f64; 3],
    width_px: f32,
    stats: &mut GeometryStats,
    mut emit: impl FnMut(ObjectSetup),
) {
    // Wider than the grid (or NaN): its side lines would not fit the edge arithmetic.
    if width_px.is_nan() || width_px > MAX_VECTOR_WIDTH_PX {
        stats.unrepresentable += 1;
        return;
    }
    let (a, b) = (to_clip(t, ends[0], colour), to_clip(t, ends[1], colour));
    let (a, b) = if clip::all_inside(&[a, b], t.guard) {
        (a, b)
    } else {
        stats.clipped += 1;
        match clip::clip_segment(a, b, &t.planes) {
            Some(ab) => ab,
            None => {
                stats.culled += 1;
                return;
            }
        }
    };
    let (Some(sa), Some(sb)) = (to_screen(t, &a), to_screen(t, &b)) else {
        stats.unrepresentable += 1;
        return;
    };
    match (VectorPrimitive {
        ends: [sa, sb],
        width_px,
    })
    .setup()
    {
        Some(setup) if !setup.planes_representable() => stats.unrepresentable += 1,
        Some(setup) if !setup.pixels.intersect(&t.screen).is_empty() => emit(setup),
        Some(_) => stats.culled += 1,
        None => stats.degenerate += 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recognisable object: its id in `pixels.x0`.
    fn object(id: i32) -> ObjectSetup {
        let mut o = ObjectSetup::vacant();
        o.pixels.x0 = id;
        o
    }

    fn ids(objects: &[ObjectSetup]) -> Vec<i32> {
        objects.iter().map(|o| o.pixels.x0).collect()
    }

    /// `objects` laid out as chunks write them: a prefix (ids 100…), then per chunk its slots
    /// (the filled ones first, spent ones −1), then stale slots (−2).
    fn layout(
        prefix: usize,
        chunks: &[(&[i32], usize, &[i32])],
    ) -> (Vec<ObjectSetup>, Vec<ChunkOutput>) {
        let mut objects: Vec<ObjectSetup> = (0..prefix as i32).map(|k| object(100 + k)).collect();
        let mut outputs = Vec::new();
        for &(filled, slots, overflow) in chunks {
            objects.extend(filled.iter().map(|&id| object(id)));
            objects.extend((filled.len()..slots).map(|_| object(-1)));
            outputs.push(ChunkOutput {
                slots,
                filled: filled.len(),
                overflow: overflow.iter().map(|&id| object(id)).collect(),
                stats: GeometryStats::default(),
            });
        }
        objects.extend((0..3).map(|_| object(-2)));
        (objects, outputs)
    }

    #[test]
    fn full_chunks_stay_where_they_are() {
        let (mut objects, chunks) = layout(1, &[(&[1, 2], 2, &[]), (&[3, 4, 5], 3, &[])]);
        let end = settle_chunks(&mut objects, 1, chunks);
        assert_eq!(ids(&objects[..end]), [100, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn unused_slots_are_closed_up_in_order() {
        let chunks: &[(&[i32], usize, &[i32])] = &[
            (&[1], 3, &[]),
            (&[], 2, &[]),
            (&[2, 3], 2, &[]),
            (&[4], 2, &[]),
        ];
        let (mut objects, chunks) = layout(2, chunks);
        let end = settle_chunks(&mut objects, 2, chunks);
        assert_eq!(ids(&objects[..end]), [100, 101, 1, 2, 3, 4]);
    }

    #[test]
    fn an_overflowing_chunk_is_followed_by_the_next_in_order() {
        let chunks: &[(&[i32], usize, &[i32])] =
            &[(&[1, 2], 2, &[3, 4]), (&[5], 3, &[]), (&[6, 7], 2, &[8])];
        let (mut objects, chunks) = layout(1, chunks);
        let end = settle_chunks(&mut objects, 1, chunks);
        assert_eq!(end, objects.len());
        assert_eq!(ids(&objects), [100, 1, 2, 3, 4, 5, 6, 7, 8]);
    }

    /// A triangle whose corners run clockwise on the screen is dropped, and counted, only
    /// in a model that culls back faces; one running counter-clockwise is always kept.
    #[test]
    fn back_faces_are_culled_only_where_the_model_asks() {
        let objects = |cull: bool| {
            format!(
                "[[objects]]\ncull_back_faces = {cull}\ntriangles = [\n\
                 [[1.0, 1.0, 0.5], [1.0, 9.0, 0.5], [9.0, 1.0, 0.5]],\n\
                 [[1.0, 1.0, 0.5], [9.0, 1.0, 0.5], [1.0, 9.0, 0.5]] ]\n"
            )
        };
        // Unlit, and flat, which lights each triangle on a path of its own.
        for shading in ["unlit", "flat"] {
            let setup = |cull| {
                let objects = objects(cull);
                crate::test_scene::pixel_setup_shaded(12, 12, [0.0; 3], "box", shading, &objects)
            };
            let (kept, culled) = (setup(false), setup(true));
            assert_eq!((kept.objects.len(), kept.stats.back_facing), (2, 0));
            assert_eq!((culled.objects.len(), culled.stats.back_facing), (1, 1));
            let front = &culled.objects[0];
            let first = &kept.objects[0];
            assert_eq!(
                front.edges, first.edges,
                "{shading}: the counter-clockwise one stays"
            );
        }
    }

    /// A frame set up in the buffers of another frame (its objects, more or fewer, with or
    /// without Fast Phong boxes, clipped or not, Gouraud and flat shading's too; its LUT
    /// rows; its vertex buffer, longer or as long, holding that frame's vertices) is the
    /// frame set up afresh.
    #[test]
    fn recycled_objects_give_the_same_frame() {
        let plain = crate::scene::file::default_scene();
        let mut fast_phong = plain.clone();
        fast_phong.shading.model = ShadingModel::FastPhong;
        let mut clipped = plain.clone();
        clipped.camera.near = 15.5;
        let mut culled = plain.clone();
        culled.camera.projection = crate::scene::Projection::Perspective { fov_y_deg: 2.0 };
        let mut gouraud = plain.clone();
        gouraud.shading.model = ShadingModel::Gouraud;
        let mut flat = plain.clone();
        flat.shading.model = ShadingModel::Flat;
        let scenes = [plain, fast_phong, clipped, culled, gouraud, flat];
        let fresh: Vec<FrameSetup> = scenes.iter().map(geometry_processor).collect();
        assert!(fresh[2].stats.clipped > 0 && fresh[2].stats.culled > 0);
        assert!(fresh[3].stats.culled > 0);
        let mut long = scenes[0].clone();
        long.models[0].mesh.positions.extend_from_within(..);
        long.models[0].mesh.normals = None;
        for (a, before) in fresh.iter().enumerate() {
            for (b, scene) in scenes.iter().enumerate() {
                let mut buffers = GeometryBuffers::default();
                // Scratch left by a model of more vertices, or of the same scene.
                let last = if a % 2 == 0 { &long } else { &scenes[a] };
                geometry_processor_into(last, &mut buffers);
                buffers.recycle(before.clone());
                let setup = geometry_processor_into(scene, &mut buffers);
                assert!(setup.objects == fresh[b].objects, "{a} -> {b}");
                assert_eq!(setup.luts.objects, fresh[b].luts.objects, "{a} -> {b}");
                assert_eq!(setup.stats, fresh[b].stats, "{a} -> {b}");
            }
        }
    }

    /// The vertex pass in lanes gives each vertex the screen vertex that [`Vertex::new`]
    /// gives it alone, bit for bit, on every vector unit the CPU has: runs of every length
    /// around a block's, for each shading algorithm that keeps no vertex, under a model
    /// transform that rotates and scales, with vertices in view, far out of it, huge, NaN
    /// and infinite, and normals tiny and of no direction.
    #[test]
    fn vertices_in_lanes_are_vertices_one_by_one() {
        let mut rng = crate::test_rng::XorShift(0x0ddb_a11c_afe5_eed5);
        let mut unit = move || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        let base = crate::scene::file::default_scene();
        let inside = base.models[0].mesh.positions.clone();
        let special = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e38, -3e30, 0.0];
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for k in 0..600 {
            let p = inside[k * 7 % inside.len()];
            let n = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5);
            let (p, n) = match k % 9 {
                0 => (p * 40.0, n),
                1 => (p, Vec3::ZERO),
                2 => (Vec3::new(special[k / 9 % 6], p.y, p.z), n),
                3 => (p, Vec3::new(n.x, special[k / 9 % 6], n.z)),
                4 => (p + Vec3::splat(unit() * 0.01), n * 1e-30),
                _ => (p + Vec3::splat(unit() - 0.5), n),
            };
            positions.push(p);
            normals.push(n);
        }
        // An image wider than 32 768 pixels has the narrowest guard band, and vertices in
        // view that the grid cannot hold (`guard_band`): only there can `fits` fail.
        let wide = [(512, false), (40_000, true)];
        let models = [
            ShadingModel::Phong,
            ShadingModel::FastPhong,
            ShadingModel::Unlit,
        ];
        for ((size, off_grid), model) in wide.into_iter().flat_map(|w| models.map(|m| (w, m))) {
            let mut scene = base.clone();
            (scene.image.width, scene.image.height) = (size, size);
            scene.shading.model = model;
            scene.models[0].transform = glam::Mat4::from_scale_rotation_translation(
                Vec3::new(1.5, 0.75, 1.0),
                glam::Quat::from_rotation_z(0.4),
                Vec3::new(0.1, -0.2, 0.05),
            );
            let m = &scene.models[0];
            let t = ModelTransform::of_frame(&scene).of_model(m);
            let alone: Vec<Option<ScreenVertex>> = positions
                .iter()
                .zip(&normals)
                .map(|(&p, &n)| Vertex::new(&scene, m, &t, p, n).ready())
                .collect();
            let ready = alone.iter().filter(|v| v.is_some()).count();
            assert!(
                ready > 150 && ready < 500,
                "{model:?}, {size} pixels: {ready} of 600 ready"
            );
            let beyond_the_grid = positions
                .iter()
                .filter(|&&p| {
                    let world = world_position(&t, p);
                    let clip = to_clip(&t, world, [0.0; 3]);
                    let (fx, fy, _) = screen_point(&t, &clip);
                    on_grid_side(&t, world, &clip) && !FixedPoint::fits(fx, fy)
                })
                .count();
            assert_eq!(beyond_the_grid > 0, off_grid, "{size} pixels");
            let bits = |v: &Option<ScreenVertex>| {
                v.map(|v| (v.pos, v.depth.to_bits(), v.attr.map(f32::to_bits)))
            };
            for unit in VectorUnit::available() {
                for len in [1, 7, 8, 9, 16, 61, 600] {
                    // A lane left unwritten would show as this.
                    let stale = ScreenVertex {
                        pos: FixedPoint { x: 1, y: 2 },
                        depth: 0.25,
                        attr: [7.0; 3],
                    };
                    let mut out = vec![Some(stale); len];
                    let run = VertexRun {
                        scene: &scene,
                        model: m,
                        t: &t,
                        positions: &positions[..len],
                        normals: &normals[..len],
                    };
                    screen_vertices_on(unit, run, &mut out);
                    for (k, (lanes, alone)) in out.iter().zip(&alone).enumerate() {
                        assert_eq!(
                            bits(lanes),
                            bits(alone),
                            "{model:?} on {unit:?}, {len}: vertex {k}"
                        );
                    }
                }
            }
        }
    }
}
