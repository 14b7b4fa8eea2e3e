//! `xsect run`: the command line of a run ([`RunArgs`]) turned into a
//! [`Job`] with the documented defaults, and the job run with the geometry
//! and progress on stderr.

use std::path::PathBuf;
use std::time::Duration;

use super::Outcome;
use crate::carry::CarryParams;
use crate::geometry::ExtractParams;
use crate::memory::{configure_allocator, default_budget, parse_size};
use crate::output::{OutputFormat, OutputOptions};
use crate::plan::Slicing;
use crate::progress::{stderr_line, Progress, ProgressMode};
use crate::run::GeometryProcessor;
use crate::run::{
    cores, max_threads, Job, CHECKPOINT_EVERY, MAX_THREADS_PER_CORE, WORKER_BYTES_PER_POINT,
};
use crate::slicing::{Axis, AxisRange};
use crate::Result;

fn parse_memory(s: &str) -> std::result::Result<u64, String> {
    parse_size(s)
}

fn parse_thickness(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t > 0.0 && t.is_finite() => Ok(t),
        _ => Err(format!("'{s}' is not a positive thickness")),
    }
}

/// Arguments of `xsect run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The point-cloud file (LAS, LAZ, PLY, XYZ text).
    pub input: PathBuf,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Slicing direction: x, y, z, pca (the cloud's longest axis) or a vector NX,NY,NZ.
    #[arg(long, default_value = "z", allow_hyphen_values = true)]
    pub axis: Axis,
    /// Slice thickness in model units [default: 3 × the estimated point spacing, as `xsect info` suggests].
    #[arg(long, conflicts_with = "slices", value_parser = parse_thickness)]
    pub thickness: Option<f64>,
    /// Number of slices of equal thickness over the range (instead of --thickness).
    #[arg(long)]
    pub slices: Option<u64>,
    /// Adapt the thickness: split slices that tangle features, merge thin or redundant ones.
    #[arg(long)]
    pub adaptive: bool,
    /// Slice only A..B along the axis (points outside are dropped and counted).
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<AxisRange>,
    /// Worker threads [default: the number of cores; at most 4 × the cores, with a warning].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Memory budget, e.g. 256MiB, 2G [default: a quarter of RAM].
    #[arg(long, value_parser = parse_memory)]
    pub memory: Option<u64>,
    /// Continue an interrupted run in OUTDIR.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Discard any earlier run in OUTDIR and start over.
    #[arg(long)]
    pub force: bool,
    /// Output formats, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "jsonl")]
    pub formats: Vec<OutputFormat>,
    /// Length unit of the coordinates, for the CAD formats: um, mm, cm, m, km, in, ft.
    #[arg(long, default_value = "mm")]
    pub units: String,
    /// DXF: also write each loop's feature points as a 3D polyline (layer FEATURES).
    #[arg(long)]
    pub feature_polylines: bool,
    /// Thin each slice to about this many points before extracting (an even, order-independent subset); 0 keeps all.
    #[arg(long, default_value_t = 2 * crate::geometry::epsilon::MAX_POINTS)]
    pub max_slice_points: usize,
    /// Do not carry holes across slices: a hole an occluder hides in some
    /// slices is then missing there (by default it is copied from the last
    /// slice that measured it and flagged `carried`).
    #[arg(long)]
    pub no_carry_holes: bool,
    /// Progress display.
    #[arg(long, value_enum, default_value = "auto")]
    pub progress: ProgressMode,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Runs `xsect run`.
pub fn main(args: &RunArgs) -> Result<Outcome> {
    // SIGINT / SIGTERM stop the run at the next checkpoint (exit 130 / 143)
    crate::signals::install();
    let job = job_of(args);
    if let Some(asked) = args.threads.filter(|&t| t > job.threads) {
        if !args.quiet {
            stderr_line(&format!(
                "xsect: warning: --threads {asked} is more than this machine can run usefully; using {} ({MAX_THREADS_PER_CORE} × its {} cores)",
                job.threads,
                cores()
            ));
        }
    }
    configure_allocator(job.cloud_fits_hint());
    let progress = Progress::new(args.progress, args.quiet);
    let processor = GeometryProcessor {
        params: job.extract.clone(),
    };
    let report = job.run(&processor, &progress)?;
    Ok(Outcome::of(&report))
}

/// A job from the command line, with the documented defaults.
pub fn job_of(a: &RunArgs) -> Job {
    let checkpoint_every = std::env::var("XSECT_CHECKPOINT_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .map_or(CHECKPOINT_EVERY, Duration::from_millis);
    let mut formats = Vec::new();
    for f in &a.formats {
        if !formats.contains(f) {
            formats.push(*f);
        }
    }
    Job {
        input: a.input.clone(),
        outdir: a.out.clone(),
        slicing: Slicing {
            axis: a.axis,
            thickness: a.thickness,
            slices: a.slices,
            adaptive: a.adaptive,
            range: a.range,
        },
        threads: a.threads.unwrap_or_else(cores).clamp(1, max_threads()),
        memory: a.memory.unwrap_or_else(default_budget),
        resume: a.resume,
        force: a.force,
        formats,
        output: OutputOptions {
            units: a.units.clone(),
            feature_polylines: a.feature_polylines,
        },
        extract: ExtractParams {
            max_points: a.max_slice_points,
            ..ExtractParams::default()
        },
        carry: CarryParams {
            enabled: !a.no_carry_holes,
            ..CarryParams::default()
        },
        checkpoint_every,
        worker_bytes_per_point: WORKER_BYTES_PER_POINT,
    }
}
