//! `xsect-gen`: synthetic point clouds with known cross-sections.
//!
//! ```text
//! xsect-gen list
//! xsect-gen cloud --shape plate_holes --points 50000000 --format las --point-format 1 \
//!     --noise 0.05 --outliers 0.001 --order shuffled --seed 1 -o /tmp/x.las
//! xsect-gen truth --shape plate_holes --axis z --at 10
//! ```
//!
//! Clouds are written streaming in constant memory (see `sampling`); the
//! truth is the exact section of the shape (see `truth`).

mod rng;
mod sampling;
mod sdf;
mod shapes;
mod truth;
mod writers;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};
use glam::DVec3;
use xsect::{Error, Result};

use crate::sampling::{GenParams, Generator, Order};
use crate::sdf::{ShapeKind, ALL_SHAPES};
use crate::shapes::Shape;
use crate::writers::ply::{PlyEncoding, PlyExtra, PlyScalar};
use crate::writers::PointWriter;

#[derive(Parser, Debug)]
#[command(
    name = "xsect-gen",
    version,
    about = "Synthetic point clouds with known cross-sections (for xsect tests and benchmarks)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum OutFormat {
    /// ASPRS LAS (uncompressed)
    Las,
    /// LASzip-compressed LAS
    Laz,
    /// Stanford PLY
    Ply,
    /// `x y z` text lines
    Xyz,
}

/// Slice axes for `truth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AxisArg {
    /// Plane x = at, frame (u, v) = (y, z).
    X,
    /// Plane y = at, frame (u, v) = (z, x).
    Y,
    /// Plane z = at, frame (u, v) = (x, y).
    Z,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Describe the shapes (add --json for a machine-readable list).
    List {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Write a cloud sampled from a shape's surface.
    Cloud(CloudArgs),
    /// Print the exact cross-section of a shape as JSON polygons.
    Truth {
        /// Shape name (see `xsect-gen list`).
        #[arg(long)]
        shape: String,
        /// Slice axis.
        #[arg(long, value_enum, default_value = "z")]
        axis: AxisArg,
        /// Oblique plane instead of --axis: normal NX,NY,NZ (normalized), the
        /// pipeline's frame (`SliceFrame::new`).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        normal: Option<Vec<f64>>,
        /// Plane position along the axis / unit normal (model units, before --translate).
        #[arg(long, allow_hyphen_values = true)]
        at: f64,
        /// Boundary sampling step in model units (straight runs are merged).
        #[arg(long, default_value_t = 0.05)]
        resolution: f64,
    },
}

#[derive(clap::Args, Debug)]
struct CloudArgs {
    /// Shape name (see `xsect-gen list`).
    #[arg(long)]
    shape: String,
    /// Total number of points, outliers included.
    #[arg(long)]
    points: u64,
    /// Output format (default: from the -o extension).
    #[arg(long, value_enum)]
    format: Option<OutFormat>,
    /// LAS/LAZ point format 0..10 (0-3 are written as LAS 1.2, 4-5 as 1.3, 6-10 as 1.4).
    #[arg(long, default_value_t = 1)]
    point_format: u8,
    /// LAS/LAZ coordinate scale (all three axes).
    #[arg(long, default_value_t = 0.0001, allow_hyphen_values = true)]
    scale: f64,
    /// Gaussian noise sigma per axis, absolute model units.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    noise: f64,
    /// Fraction of the points that are outliers (uniform in the bbox grown 10 % per side).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    outliers: f64,
    /// Point order.
    #[arg(long, value_enum, default_value = "shuffled")]
    order: Order,
    /// With an ordered --order: write exactly the same points, in a
    /// pseudo-random order (compare runs on ordered vs shuffled input).
    #[arg(long)]
    permute: bool,
    /// Leave K spherical gaps (radius 4..10, centred on the surface) unsampled,
    /// like occluders; the point count is kept.
    #[arg(long, default_value_t = 0)]
    gaps: usize,
    /// An occluder gap at a given place: X,Y,Z,R (model coordinates; may
    /// repeat), added to the random --gaps.
    #[arg(long = "gap", allow_hyphen_values = true)]
    gap: Vec<String>,
    /// Write the gaps (centre, radius; model coordinates) to this JSON file.
    #[arg(long)]
    gaps_out: Option<PathBuf>,
    /// Random seed (same seed and options: byte-identical file).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Ordered modes: cells are at most this many units across.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    cell: f64,
    /// `tiles` order: tile edge length.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    tile: f64,
    /// `scanlines` order: line spacing along z.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    line: f64,
    /// Translate the cloud, e.g. 500000,4000000,100 (UTM-like coordinates).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    translate: Option<Vec<f64>>,
    /// PLY encoding.
    #[arg(long, value_enum, default_value = "binary-little-endian")]
    ply_encoding: PlyEncoding,
    /// PLY x, y, z scalar type.
    #[arg(long, value_enum, default_value = "float32")]
    ply_type: PlyScalar,
    /// PLY extra vertex properties, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    ply_extra: Vec<PlyExtra>,
    /// XYZ: digits after the decimal point.
    #[arg(long, default_value_t = 6)]
    decimals: usize,
    /// XYZ: separate values with commas instead of spaces.
    #[arg(long)]
    xyz_comma: bool,
    /// XYZ: start with an `x y z` header line.
    #[arg(long)]
    xyz_header: bool,
    /// Output file.
    #[arg(short, long)]
    output: PathBuf,
    /// LAS: write through the `las` crate instead of the built-in writer
    /// (slower; kept for comparison).
    #[arg(long, hide = true)]
    las_crate: bool,
    /// No summary on stderr.
    #[arg(short, long)]
    quiet: bool,
}

fn parse_shape(name: &str) -> Result<ShapeKind> {
    ShapeKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = ALL_SHAPES.iter().map(|s| s.name()).collect();
        Error::usage(
            format!("unknown shape '{name}'"),
            format!("use one of: {} (xsect-gen list)", names.join(", ")),
        )
    })
}

fn format_from_path(path: &Path) -> Result<OutFormat> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("las") => Ok(OutFormat::Las),
        Some("laz") => Ok(OutFormat::Laz),
        Some("ply") => Ok(OutFormat::Ply),
        Some("xyz" | "txt" | "pts" | "csv") => Ok(OutFormat::Xyz),
        _ => Err(Error::usage(
            format!("cannot tell the output format from '{}'", path.display()),
            "name the file .las/.laz/.ply/.xyz or pass --format",
        )),
    }
}

fn check_args(a: &CloudArgs) -> Result<()> {
    let bad = |what: String, hint: &str| Err(Error::usage(what, hint));
    if !(a.noise.is_finite() && a.noise >= 0.0) {
        return bad(
            format!("--noise {} is not a sigma", a.noise),
            "use --noise 0 or more, e.g. 0.05",
        );
    }
    if !(0.0..=1.0).contains(&a.outliers) {
        return bad(
            format!("--outliers {} is not a fraction", a.outliers),
            "use a value in 0..1, e.g. 0.001",
        );
    }
    for (name, v) in [("--cell", a.cell), ("--tile", a.tile), ("--line", a.line)] {
        if !(v.is_finite() && v >= 0.01) {
            return bad(
                format!("{name} {v} is too small"),
                "use at least 0.01 model units",
            );
        }
    }
    if a.point_format > 10 {
        return bad(
            format!("--point-format {} does not exist", a.point_format),
            "use 0..10",
        );
    }
    if a.permute && a.order == Order::Shuffled {
        return bad(
            "--permute needs an ordered --order".into(),
            "use e.g. --order sorted-z --permute (the same points as --order sorted-z, shuffled)",
        );
    }
    if a.decimals > 17 {
        return bad(
            format!("--decimals {} is too many", a.decimals),
            "use 0..17",
        );
    }
    if let Some(t) = &a.translate {
        if t.len() != 3 || t.iter().any(|v| !v.is_finite()) {
            return bad(
                format!("--translate {t:?} is not finite"),
                "use three numbers, e.g. 500000,4000000,0",
            );
        }
    }
    if let Some(parent) = a.output.parent() {
        if !parent.as_os_str().is_empty() && !parent.is_dir() {
            return bad(
                format!("output directory {} does not exist", parent.display()),
                "create it first or choose another -o",
            );
        }
    }
    Ok(())
}

fn cloud(a: CloudArgs) -> Result<()> {
    check_args(&a)?;
    let kind = parse_shape(&a.shape)?;
    let format = match a.format {
        Some(f) => f,
        None => format_from_path(&a.output)?,
    };
    let translate = match &a.translate {
        Some(t) => [t[0], t[1], t[2]],
        None => [0.0; 3],
    };
    let shape = Shape::new(kind);
    if a.gaps > 100 {
        return Err(Error::usage(
            format!("--gaps {} is too many", a.gaps),
            "use at most 100 gaps",
        ));
    }
    let mut gaps = sampling::make_gaps(&shape, a.gaps, a.seed);
    for g in &a.gap {
        let v: Vec<f64> = g
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .unwrap_or_default();
        if v.len() != 4 || v.iter().any(|x| !x.is_finite()) || v[3] <= 0.0 {
            return Err(Error::usage(
                format!("--gap {g}: not X,Y,Z,R"),
                "give four numbers, the last (the radius) > 0, e.g. --gap 36,22,18,13",
            ));
        }
        gaps.push(sampling::Gap {
            centre: [v[0], v[1], v[2]],
            radius: v[3],
        });
    }
    let uncovered = sampling::uncovered_fraction(&shape, &gaps, a.seed);
    if uncovered < 0.05 {
        return Err(Error::usage(
            format!(
                "{} gaps cover {:.0} % of the {} surface",
                a.gaps,
                100.0 * (1.0 - uncovered),
                kind.name()
            ),
            "use fewer --gaps",
        ));
    }
    if let Some(p) = &a.gaps_out {
        let text = serde_json::to_string_pretty(&gaps).unwrap_or_default();
        std::fs::write(p, text + "\n").map_err(|e| Error::io(p, e))?;
    }
    let params = GenParams {
        points: a.points,
        noise: a.noise,
        outliers: a.outliers,
        order: a.order,
        seed: a.seed,
        cell: a.cell,
        tile: a.tile,
        line: a.line,
        translate,
        permute: a.permute,
        gaps,
    };
    // LAS offset: floor of the outlier box (which holds all points but noise tails)
    let (olo, _) = sampling::outlier_box(&shape);
    let offset = [
        (olo[0] + translate[0]).floor(),
        (olo[1] + translate[1]).floor(),
        (olo[2] + translate[2]).floor(),
    ];
    let scale = [a.scale; 3];
    let comment = format!(
        "xsect-gen shape={} points={} noise={} outliers={} order={:?} gaps={} seed={}",
        kind.name(),
        a.points,
        a.noise,
        a.outliers,
        a.order,
        params.gaps.len(),
        a.seed
    );
    let t0 = Instant::now();
    let mut gen = Generator::new(shape, params)?;
    let mut writer: Box<dyn PointWriter> = match format {
        OutFormat::Las if a.las_crate => Box::new(writers::laz::LazWriter::create(
            &a.output,
            a.point_format,
            scale,
            offset,
            false,
        )?),
        OutFormat::Las => Box::new(writers::las::LasWriter::create(
            &a.output,
            a.point_format,
            scale,
            offset,
            a.points,
        )?),
        OutFormat::Laz => Box::new(writers::laz::LazWriter::create(
            &a.output,
            a.point_format,
            scale,
            offset,
            true,
        )?),
        OutFormat::Ply => Box::new(writers::ply::PlyWriter::create(
            &a.output,
            a.ply_encoding,
            a.ply_type,
            &a.ply_extra,
            a.points,
            &comment,
        )?),
        OutFormat::Xyz => Box::new(writers::xyz::XyzWriter::create(
            &a.output,
            a.decimals,
            if a.xyz_comma { ',' } else { ' ' },
            a.xyz_header,
        )?),
    };
    let written = (|| {
        let mut chunk = Vec::with_capacity(1 << 16);
        let mut index = 0u64;
        loop {
            chunk.clear();
            let n = gen.fill(&mut chunk, 1 << 16);
            if n == 0 {
                break;
            }
            writer.write(&chunk, index)?;
            index += n as u64;
        }
        Ok::<_, Error>((index, writer.finish()?))
    })();
    let (index, bytes) = match written {
        Ok(v) => v,
        Err(e) => {
            // an incomplete regular file is worse than none (never touch devices)
            if std::fs::metadata(&a.output)
                .map(|m| m.is_file())
                .unwrap_or(false)
            {
                let _ = std::fs::remove_file(&a.output);
            }
            return Err(e);
        }
    };
    let secs = t0.elapsed().as_secs_f64();
    if !a.quiet {
        eprintln!(
            "xsect-gen: wrote {} points ({:.1} MB, {:?}, {} cells) to {} in {:.2} s ({:.1} Mpts/s)",
            index,
            bytes as f64 / 1e6,
            a.order,
            gen.cell_count(),
            a.output.display(),
            secs,
            index as f64 / secs.max(1e-9) / 1e6
        );
    }
    Ok(())
}

fn list(json: bool) -> Result<()> {
    let mut out = std::io::stdout().lock();
    let io = |e| Error::io(Path::new("<stdout>"), e);
    if json {
        let items: Vec<serde_json::Value> = ALL_SHAPES
            .iter()
            .map(|&k| {
                let (lo, hi) = k.bbox();
                serde_json::json!({
                    "name": k.name(),
                    "description": shapes::describe(k),
                    "bounds": {"min": lo, "max": hi},
                    "surface_area": Shape::new(k).area(),
                })
            })
            .collect();
        writeln!(out, "{}", serde_json::Value::Array(items)).map_err(io)?;
    } else {
        for &k in &ALL_SHAPES {
            let (lo, hi) = k.bbox();
            writeln!(
                out,
                "{:<12} bounds {:?}..{:?}, area {:.1}\n  {}\n",
                k.name(),
                lo,
                hi,
                Shape::new(k).area(),
                shapes::describe(k)
            )
            .map_err(io)?;
        }
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::List { json } => list(json),
        Command::Cloud(a) => cloud(a),
        Command::Truth {
            shape,
            axis,
            normal,
            at,
            resolution,
        } => {
            let kind = parse_shape(&shape)?;
            if !at.is_finite() {
                return Err(Error::usage(
                    format!("--at {at} is not finite"),
                    "give a plane position",
                ));
            }
            if !(resolution.is_finite() && (1e-3..=5.0).contains(&resolution)) {
                return Err(Error::usage(
                    format!("--resolution {resolution} is out of range"),
                    "use 0.001..5 model units (default 0.05)",
                ));
            }
            let n = match normal {
                Some(n) => {
                    let ok = n.len() == 3 && n.iter().all(|v| v.is_finite());
                    let v = if ok {
                        DVec3::new(n[0], n[1], n[2])
                    } else {
                        DVec3::ZERO
                    };
                    if !v.length().is_finite() || v.length() <= 1e-9 {
                        return Err(Error::usage(
                            format!("--normal {n:?} is not a direction"),
                            "give three numbers, not all zero, e.g. --normal 0.3,0,1",
                        ));
                    }
                    v
                }
                None => match axis {
                    AxisArg::X => DVec3::X,
                    AxisArg::Y => DVec3::Y,
                    AxisArg::Z => DVec3::Z,
                },
            };
            let frame = xsect::slicing::SliceFrame::new(n, at);
            let nodes = truth::grid_nodes(kind, &frame, resolution);
            if nodes > 4e8 {
                return Err(Error::usage(
                    format!("--resolution {resolution} needs a grid of {nodes:.0} nodes"),
                    "use a coarser --resolution (0.05 samples arcs densely; straight edges are exact anyway)",
                ));
            }
            let section = truth::section(kind, &frame, resolution);
            let mut out = std::io::stdout().lock();
            writeln!(out, "{}", section.to_json(kind))
                .map_err(|e| Error::io(Path::new("<stdout>"), e))
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if matches!(e, Error::Usage { .. }) {
                2
            } else {
                1
            };
            eprintln!("xsect-gen: error: {e}");
            ExitCode::from(code)
        }
    }
}
