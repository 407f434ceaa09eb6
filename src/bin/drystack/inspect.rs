//! `drystack inspect`: what the library makes of a scan.

use clap::Args;
use drystack::rock::{inspect, Decomposition, ScanOptions, ScanReport, Units};
use std::path::PathBuf;

#[derive(Args)]
pub struct InspectArgs {
    /// Mesh files: PLY (ASCII or binary), OBJ or STL.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Length units of the files: m, mm, or auto (metres when the largest
    /// extent is 0.01–5, millimetres when it is 10–5000, refused otherwise).
    #[arg(long, default_value = "auto", value_parser = parse_units)]
    units: Units,
    /// Uniform density, kg/m³.
    #[arg(long, default_value_t = 2700.0)]
    density: f64,
    /// Split a stone into convex pieces when its volume is below this fraction of
    /// its convex hull's (0: simulate every stone as its hull).
    #[arg(long, default_value_t = 0.95)]
    decompose_below: f64,
    /// Print one JSON object per file instead of text.
    #[arg(long)]
    json: bool,
}

pub fn parse_units(s: &str) -> Result<Units, String> {
    Units::parse(s).ok_or_else(|| format!("units must be m, mm or auto, not {s:?}"))
}

pub fn run(a: &InspectArgs) -> Result<(), String> {
    let opts = ScanOptions {
        units: a.units,
        density: a.density,
        decomposition: Decomposition {
            below_hull_ratio: a.decompose_below,
            ..Decomposition::default()
        },
        ..ScanOptions::default()
    };
    let mut failed = 0;
    for f in &a.files {
        match inspect(f, &opts) {
            Ok(r) if a.json => {
                println!("{}", serde_json::to_string(&r).map_err(crate::msg)?)
            }
            Ok(r) => print_report(&r, a.density),
            Err(e) => {
                failed += 1;
                eprintln!("drystack inspect: {e}");
            }
        }
    }
    match failed {
        0 => Ok(()),
        n => Err(format!(
            "{n} of {} files could not be inspected",
            a.files.len()
        )),
    }
}

fn print_report(r: &ScanReport, density: f64) {
    let v3 = |v: [f64; 3], p: usize| format!("{:.p$}, {:.p$}, {:.p$}", v[0], v[1], v[2]);
    println!("{}", r.path.display());
    println!("  format       {:?}, read in {}", r.format, r.units);
    println!(
        "  mesh         {} vertices ({} in the file), {} triangles",
        r.vertices, r.file_vertices, r.triangles
    );
    if r.defects.total() == 0 {
        println!("  closed       yes");
    } else {
        println!(
            "  closed       no: {} boundary edges, {} non-manifold (refused as a rock)",
            r.defects.boundary, r.defects.non_manifold
        );
    }
    println!("  extents      {} m", v3(r.extents, 4));
    println!(
        "  box centre   {} m (the rock frame's origin)",
        v3(r.centre, 4)
    );
    match &r.solid {
        Some(s) => {
            println!(
                "  volume       {:.4e} m³ ({:.3} of its convex hull's)",
                s.volume, s.hull_ratio
            );
            if s.pieces > 1 {
                println!(
                    "  physics      {} convex pieces, {:.3} of its volume",
                    s.pieces, s.pieces_volume_ratio
                );
            } else {
                println!(
                    "  physics      its convex hull, {:.3} of its volume",
                    s.pieces_volume_ratio
                );
            }
            println!("  mass         {:.4} kg at {density} kg/m³", s.mass);
            println!("  com          {} m, in the file's frame", v3(s.com, 5));
            println!(
                "  inertia      {:.4e}, {:.4e}, {:.4e} kg·m² (principal, about the com)",
                s.principal_inertia[0], s.principal_inertia[1], s.principal_inertia[2]
            );
        }
        None if r.defects.total() == 0 => {
            println!("  volume       none: the triangles face inwards")
        }
        None => {}
    }
}
