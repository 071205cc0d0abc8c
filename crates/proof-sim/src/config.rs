//! The simulated machine's parameters: how many units of each kind, their latencies and
//! initiation intervals, the FIFO depth, the clock.
//!
//! In: built by the CLI (`proof simulate` flags) or by tests. Out: read by every unit model.
//! [`SimConfig::validate`] refuses values no hardware could have (zero processors, a zero
//! initiation interval) with a message naming the parameter.

use serde::Serialize;

/// §4.2: what to do when the scene has more objects than the OPP has object processors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Remedy {
    /// Feed the OPP's output back to its input: `ceil(objects / ops)` passes over the frame,
    /// the OPs reloaded with the next `ops` objects before each pass.
    Feedback,
    /// Reuse one OP for several objects whose y-ranges do not overlap (an interval colouring
    /// by y-range); if that still needs more OPs than there are, feed back the colour classes
    /// that do not fit.
    Reuse,
}

impl Remedy {
    pub fn name(self) -> &'static str {
        match self {
            Remedy::Feedback => "feedback",
            Remedy::Reuse => "reuse",
        }
    }
}

/// The order in which objects are laid out along the chain (feedback).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChainOrder {
    /// As the geometry processor produced them (the scene's model and primitive order).
    Geometry,
    /// Closest first (by the depth at the centre of the object's bounding box).
    FrontToBack,
    /// Farthest first.
    BackToFront,
}

impl ChainOrder {
    pub const ALL: [ChainOrder; 3] = [
        ChainOrder::Geometry,
        ChainOrder::FrontToBack,
        ChainOrder::BackToFront,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ChainOrder::Geometry => "geometry",
            ChainOrder::FrontToBack => "front-to-back",
            ChainOrder::BackToFront => "back-to-front",
        }
    }
}

/// The object processor pipeline (§4).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OppConfig {
    /// Object processors in the chain; `None`: one per object.
    pub ops: Option<u32>,
    /// Words (list entries or pixel headers) each OP's FIFO holds beyond its comparator
    /// register (§4.3). 0 = no FIFO: every jam stalls the chain up to the input.
    pub fifo_depth: u32,
    /// Time slots from a word entering an OP to it leaving: fill latency only.
    pub op_latency: u32,
    pub remedy: Remedy,
    pub order: ChainOrder,
    /// Slots the load bus needs to write one object's registers into an OP.
    pub load_cycles: u32,
}

impl Default for OppConfig {
    fn default() -> Self {
        OppConfig {
            ops: None,
            fifo_depth: 1,
            op_latency: 1,
            remedy: Remedy::Feedback,
            order: ChainOrder::Geometry,
            load_cycles: 8,
        }
    }
}

/// The shading stage (§5.2.1): pipelines of light-source processors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShadingConfig {
    /// Parallel pipelines; `None`: as many as needed to keep up with the OPP.
    pub pipelines: Option<u32>,
    /// Slots one light-source processor takes for one entry.
    pub latency: u32,
    /// Slots between two entries entering one light-source processor (1 = fully pipelined).
    pub initiation_interval: u32,
}

impl Default for ShadingConfig {
    fn default() -> Self {
        ShadingConfig {
            pipelines: None,
            latency: 16,
            initiation_interval: 16,
        }
    }
}

/// The filter stage (§6.2): subscanline processors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FilterConfig {
    /// Filter processors; `None`: as many as needed to keep up with the shading stage.
    pub processors: Option<u32>,
    /// Slots per subscanline job before the first entry (load the list head, clear the row).
    pub setup_cycles: u32,
    /// Slots per list entry a subscanline processor walks (8 subpixel tests via the
    /// distance tree of §6.1, then the weighted colour accumulation).
    pub entry_cycles: u32,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            processors: None,
            setup_cycles: 2,
            entry_cycles: 4,
        }
    }
}

/// The whole machine.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimConfig {
    pub opp: OppConfig,
    pub shading: ShadingConfig,
    pub filter: FilterConfig,
    /// The clock every unit runs at (§3.3: one clock distributed along the pipeline).
    pub clock_mhz: f64,
    /// The frame rate the "processors needed" figures are computed for.
    pub target_fps: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            opp: OppConfig::default(),
            shading: ShadingConfig::default(),
            filter: FilterConfig::default(),
            clock_mhz: 20.0,
            target_fps: 30.0,
        }
    }
}

impl SimConfig {
    /// Checks every parameter; the message names the offending one.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |v: u32, name: &str| {
            if v == 0 {
                Err(format!("{name} must be at least 1"))
            } else {
                Ok(())
            }
        };
        if let Some(n) = self.opp.ops {
            positive(n, "ops")?;
        }
        if let Some(p) = self.shading.pipelines {
            positive(p, "shading pipelines")?;
        }
        if let Some(f) = self.filter.processors {
            positive(f, "filter processors")?;
        }
        positive(self.opp.op_latency, "op latency")?;
        positive(self.shading.latency, "light-source processor latency")?;
        positive(
            self.shading.initiation_interval,
            "light-source processor initiation interval",
        )?;
        positive(self.filter.entry_cycles, "filter cycles per entry")?;
        if !(self.clock_mhz.is_finite() && self.clock_mhz > 0.0) {
            return Err(format!("clock {} MHz must be positive", self.clock_mhz));
        }
        if !(self.target_fps.is_finite() && self.target_fps > 0.0) {
            return Err(format!(
                "target {} frames/s must be positive",
                self.target_fps
            ));
        }
        Ok(())
    }

    pub fn clock_hz(&self) -> f64 {
        self.clock_mhz * 1e6
    }
}
