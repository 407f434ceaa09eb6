//! `drystack wall`: plan and place scanned stones one by one on a simulated
//! site, and report where each came to rest as a transform of its scan.

use clap::Args;
use drystack::bullet::{PhysicsMode, Pose};
use drystack::env::{EnvConfig, Site};
use drystack::plan::wall::{stone_size, wall_ad};
use drystack::plan::{build_pile, build_wall, Scene, WallOptions, WallStone};
use drystack::rock::{Decomposition, Rock, ScanOptions, Units};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct WallArgs {
    /// The stones: mesh files (PLY, OBJ, STL), or folders whose mesh files are all
    /// tried (a file that is not a closed stone is skipped with a warning there, but
    /// refused when named). Placed in the order given, a folder's files sorted by name.
    #[arg(long, num_args = 1.., required_unless_present = "pile", conflicts_with = "pile")]
    rocks: Vec<PathBuf>,
    /// A pile of stones, read as --rocks is, whose order the planner chooses: at each
    /// step it picks which remaining stone goes next, on which face, at what yaw and
    /// where, until each is placed once.
    #[arg(long, num_args = 1..)]
    pile: Vec<PathBuf>,
    /// With --pile: the (stone, face) forms that a dry pass on the maps keeps for
    /// simulation at each step (each at every yaw).
    #[arg(long, default_value_t = drystack::plan::pile::PILE_KEEP)]
    keep: usize,
    /// Length units of the files: m, mm, or auto (metres when the largest extent is
    /// 0.01–5, millimetres when it is 10–5000).
    #[arg(long, default_value = "auto", value_parser = crate::inspect::parse_units)]
    units: Units,
    /// Uniform density of the stones, kg/m³.
    #[arg(long, default_value_t = 2700.0)]
    density: f64,
    /// The site's extent, m, as W,D (along x, along y); its corner is the origin.
    #[arg(long, default_value = "1.7,0.8", value_parser = parse_pair)]
    site: [f64; 2],
    /// A scanned ground (PLY, OBJ, STL; an open surface such as a site scan) under the
    /// stones instead of the flat ground: laid with its lowest point at z = 0 and its
    /// bounding box's low corner at the site's origin (a scan in a z-up sensor frame).
    #[arg(long, conflicts_with = "ground_points")]
    ground: Option<PathBuf>,
    /// A point cloud of the site as the ground (PLY vertices, or XYZ text: `.xyz`,
    /// `.txt`, `.pts`), made into a height field of --ground-cell-mm cells (the
    /// highest point in each; empty cells take their lowest neighbour's) and laid
    /// as --ground is.
    #[arg(long)]
    ground_points: Option<PathBuf>,
    /// Cell side of the --ground-points height field, mm.
    #[arg(long, default_value_t = 10.0)]
    ground_cell_mm: f64,
    /// Simplify the stones' physics and map shapes (each convex piece re-hulled
    /// from its points clustered in cubes of this side) and the ground (vertex
    /// clustering), mm; 0 keeps every mesh as read. Mass properties stay the
    /// true meshes'.
    #[arg(long, default_value_t = 0.0)]
    simplify_mm: f64,
    /// Length units of --ground or --ground-points: m, mm or auto.
    #[arg(long, default_value = "auto", value_parser = crate::inspect::parse_units)]
    ground_units: Units,
    /// The goal rectangle, m, as x0,y0,x1,y1. Default: sized to the stones, --height
    /// high, as deep across as their median middle extent and long enough along x to
    /// hold their volume, from the site's low-x end (5 % in) and centred across.
    #[arg(long, value_parser = parse_rect, allow_hyphen_values = true)]
    goal: Option<[f64; 4]>,
    /// Height of the goal, m: the wall's height (heights are observed up to it plus
    /// one stone size).
    #[arg(long, default_value_t = 0.25, allow_hyphen_values = true)]
    height: f64,
    /// Place the list of stones this many times over (a quarry's delivery of
    /// similar stones), each time in the order given.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Pixels across the object map (the largest stone at any face and yaw fits in it;
    /// the site's pixel size follows).
    #[arg(long, default_value_t = 48)]
    object_pixels: usize,
    /// Resting faces tried per stone (its most probable stable poses).
    #[arg(long, default_value_t = 3)]
    faces: usize,
    /// Proposals per yaw and face.
    #[arg(long, default_value_t = 3)]
    candidates: usize,
    /// Yaws per proposal, evenly over a full turn.
    #[arg(long, default_value_t = 4)]
    yaws: usize,
    /// Physics of the planner's trial placements (the placing itself is exact).
    #[arg(long, default_value = "fast")]
    plan_physics: PhysicsMode,
    /// The planner's seed (and the placement error's stream).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A robot's placement error each stone is placed with, POSITION,YAW[,TILT] (8mm,3deg; the
    /// next plan starts from the wall as it came to rest); exact placing by default.
    #[arg(long, value_parser = crate::planner_args::parse_noise)]
    placement_noise: Option<drystack::env::PlacementNoise>,
    /// Robust planning (each proposal scored over sampled placement errors of
    /// --placement-noise, or of --planner-noise): its options.
    #[command(flatten)]
    robust: crate::planner_args::RobustArgs,
    /// Write wall.json, wall.glb (the ground and the stones at rest, glTF binary),
    /// top.png and overhead.png here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON (one object per stone, then the summary) instead of the table.
    #[arg(long)]
    json: bool,
}

fn parse_floats<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("{N} numbers separated by commas, got {}", v.len()))
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    parse_floats::<2>(s)
}

fn parse_rect(s: &str) -> Result<[f64; 4], String> {
    parse_floats::<4>(s)
}

/// The mesh files of `arg`: itself, or a folder's PLY, OBJ and STL files sorted.
fn mesh_files(arg: &Path) -> Result<Vec<(PathBuf, bool)>, String> {
    if !arg.is_dir() {
        return Ok(vec![(arg.to_path_buf(), true)]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(arg)
        .map_err(|e| format!("{}: {e}", arg.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| ["ply", "obj", "stl"].contains(&x.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    Ok(files.into_iter().map(|f| (f, false)).collect())
}

/// The stones of `--rocks`, simplified when asked (printing what that did).
fn load_stones(a: &WallArgs, cell: f64) -> Result<Vec<Rock>, String> {
    let opts = ScanOptions {
        units: a.units,
        density: a.density,
        decomposition: Decomposition::default(),
        ..ScanOptions::default()
    };
    let mut stones: Vec<Rock> = Vec::new();
    for arg in a.rocks.iter().chain(&a.pile) {
        for (file, named) in mesh_files(arg)? {
            match Rock::from_scan(&file, &opts) {
                Ok(r) => stones.push(r),
                Err(e) if named => return Err(drystack::report(&e)),
                // The error names the file.
                Err(e) => eprintln!("drystack wall: skipped {}", drystack::report(&e)),
            }
        }
    }
    if stones.is_empty() {
        return Err("no stone to build with".into());
    }
    if cell > 0.0 {
        let t0 = std::time::Instant::now();
        let before: usize = stones.iter().map(|r| r.shape().vertices.len()).sum();
        stones = stones.iter().map(|r| r.simplified(cell)).collect();
        let after: usize = stones.iter().map(|r| r.shape().vertices.len()).sum();
        if !a.json {
            println!(
                "simplified the stones' shapes at {} mm: {before} → {after} hull points in {:.3} s",
                a.simplify_mm,
                t0.elapsed().as_secs_f64()
            );
        }
    }
    Ok(stones)
}

/// The `--ground` scan laid on `site` (simplified when asked), raising the
/// site's observed heights by its top; `None` without `--ground`.
fn load_ground(
    a: &WallArgs,
    cell: f64,
    site: &mut Site,
) -> Result<Option<drystack::env::ground::Ground>, String> {
    let in_file = |path: &Path, e: &(dyn std::error::Error + 'static)| {
        format!("{}: {}", path.display(), drystack::report(e))
    };
    let (path, surface) = match (&a.ground, &a.ground_points) {
        (Some(path), _) => {
            let surface = drystack::rock::read_surface(path, a.ground_units)
                .map_err(|e| drystack::report(&e))?;
            (path, surface)
        }
        (None, Some(path)) => {
            let points = drystack::rock::read_points(path, a.ground_units)
                .map_err(|e| drystack::report(&e))?;
            let field = drystack::env::ground::height_field(&points, a.ground_cell_mm / 1000.0)
                .map_err(|e| in_file(path, &e))?;
            if !a.json {
                println!(
                    "ground points: {} points → a height field of {} vertices in {} mm cells",
                    points.len(),
                    field.vertices.len(),
                    a.ground_cell_mm
                );
            }
            (path, field)
        }
        (None, None) => return Ok(None),
    };
    let (mut laid, shift) = drystack::env::ground::level(&surface, [0.0, 0.0]);
    if cell > 0.0 {
        let t0 = std::time::Instant::now();
        let simple = laid.clustered(cell);
        let (full, coarse) = (
            drystack::env::ground::ground_heights(&laid, site),
            drystack::env::ground::ground_heights(&simple, site),
        );
        // Where both cover a pixel, and how many pixels gained or lost cover.
        let diffs: Vec<f64> = full
            .iter()
            .zip(&coarse)
            .filter(|(f, c)| **f > 0.0 && **c > 0.0)
            .map(|(f, c)| (f - c).abs())
            .collect();
        let changed = full
            .iter()
            .zip(&coarse)
            .filter(|(f, c)| (**f > 0.0) != (**c > 0.0))
            .count();
        let mean = diffs.iter().sum::<f64>() / diffs.len().max(1) as f64;
        let max = diffs.iter().copied().fold(0.0, f64::max);
        if !a.json {
            println!(
                "simplified the ground at {} mm: {} → {} triangles in {:.3} s; its \
                 height map moved {:.1} mm on average, {:.1} mm at most, and {changed} \
                 of {} pixels changed cover",
                a.simplify_mm,
                laid.triangles.len(),
                simple.triangles.len(),
                t0.elapsed().as_secs_f64(),
                mean * 1000.0,
                max * 1000.0,
                full.len()
            );
        }
        laid = simple;
    }
    let (_, hi) = laid.bounds();
    // Heights are observed up to the ground's top plus the wall.
    site.max_z += hi[2];
    if !a.json {
        println!(
            "ground: {} ({} triangles), {:.3} × {:.3} m, up to {:.3} m, moved by \
             ({:.4}, {:.4}, {:.4}) m from its file's frame",
            path.display(),
            laid.triangles.len(),
            hi[0],
            hi[1],
            hi[2],
            shift[0],
            shift[1],
            shift[2]
        );
    }
    let ground = drystack::env::ground::Ground::new(laid).map_err(|e| in_file(path, &e))?;
    Ok(Some(ground))
}

pub fn run(a: &WallArgs) -> Result<(), String> {
    if !(a.simplify_mm.is_finite() && a.simplify_mm >= 0.0) {
        return Err(format!("--simplify-mm must be ≥ 0, got {}", a.simplify_mm));
    }
    let cell = a.simplify_mm / 1000.0;
    let stones = load_stones(a, cell)?;
    let size = stone_size(&stones);
    let stones: Vec<Rock> = (0..a.repeat.max(1))
        .flat_map(|_| stones.iter().cloned())
        .collect();
    let [w, d] = a.site;
    if !(a.height.is_finite() && a.height > 0.0) {
        return Err(format!("--height must be > 0 m, got {}", a.height));
    }
    let mut site =
        Site::for_stones(w, d, size, a.object_pixels).map_err(|e| drystack::report(&e))?;
    site.max_z = a.height + site.object_side();
    let ground = load_ground(a, cell, &mut site)?;
    let goal = a
        .goal
        .unwrap_or_else(|| drystack::plan::wall::pile_goal(&stones, &site, a.height));
    let mut scene = Scene::new(EnvConfig {
        site,
        ground,
        placement_noise: a.placement_noise.unwrap_or_default(),
        ..EnvConfig::default()
    });
    scene
        .set_goal(goal[0], goal[1], goal[2], goal[3])
        .map_err(|e| drystack::report(&e))?;
    let options = WallOptions {
        faces: a.faces,
        planner: a.robust.over(drystack::plan::LookaheadConfig {
            candidates: a.candidates,
            yaws: a.yaws,
            physics: Some(a.plan_physics),
            ..WallOptions::default().planner
        }),
        seed: a.seed,
        keep: a.keep,
    };
    if !a.json {
        println!(
            "drystack wall: {} stones on a {w} × {d} m site ({} × {} px of {:.1} mm; stones up \
             to {size:.3} m across), goal [{:.3}, {:.3}] × [{:.3}, {:.3}] m up to {:.3} m",
            stones.len(),
            site.rows,
            site.cols,
            site.pixel * 1000.0,
            goal[0],
            goal[2],
            goal[1],
            goal[3],
            site.goal_z()
        );
        println!(
            "{:>3} {:<22} {:>4} {:>6} {:>8} {:>24} {:>9} {:>8} {:>6}",
            "#", "stone", "face", "yaw °", "plan s", "rest x, y, z m", "err mm", "err °", "IoU"
        );
    }
    let mut k = 0;
    let report = |s: &WallStone| {
        k += 1;
        if a.json {
            println!("{}", serde_json::to_string(s).unwrap_or_default());
        } else {
            print_stone(k, s);
        }
    };
    let built = if a.pile.is_empty() {
        build_wall(&mut scene, &stones, &options, report)
    } else {
        build_pile(&mut scene, &stones, &options, report)
    }
    .map_err(|e| drystack::report(&e))?;
    let summary = summarise(&scene, &built, goal, a.json);
    if let Some(dir) = &a.out {
        write_outputs(dir, &scene, &built, &summary)?;
        if !a.json {
            println!(
                "wrote wall.json, wall.glb, top.png and overhead.png to {}",
                dir.display()
            );
        }
    }
    Ok(())
}

/// The wall's IoU, AD, decision times and prediction error, printed (one
/// JSON object with `json`) and returned for wall.json.
fn summarise(scene: &Scene, built: &[WallStone], goal: [f64; 4], json: bool) -> serde_json::Value {
    let ad = wall_ad(scene, built);
    let first = scene.rocks().len() - built.len();
    let (touching, largest_group) = drystack::plan::wall::contact_groups(scene, first);
    let iou = scene.iou().unwrap_or(0.0);
    let mut times: Vec<f64> = built.iter().map(|s| s.decision_s).collect();
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let errors: Vec<f64> = built.iter().filter_map(|s| s.position_error).collect();
    let mean_error = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let summary = serde_json::json!({
        "stones": built.len(),
        "site": scene.site(),
        "goal": goal,
        "iou": iou,
        "ad": ad,
        "decision_median_s": median,
        "decision_max_s": times[times.len() - 1],
        "mean_position_error_m": mean_error,
        "touching": touching,
        "largest_group": largest_group,
    });
    if json {
        println!("{summary}");
    } else {
        println!(
            "{} stones placed: IoU {iou:.3}, AD {ad:.3}; {touching} touch another, {largest_group} \
             in the largest group; decision median {median:.2} s (max {:.2} s); prediction error \
             {:.1} mm on average",
            built.len(),
            times[times.len() - 1],
            mean_error * 1000.0
        );
    }
    summary
}

fn print_stone(k: usize, s: &WallStone) {
    let p = s.rest.position;
    let err = |e: Option<f64>, f: f64| e.map_or("-".into(), |e| format!("{:.1}", e * f));
    let name = match s.pile_index {
        Some(i) => format!("{} [{i}]", s.name),
        None => s.name.clone(),
    };
    println!(
        "{:>3} {:<22} {:>4} {:>6.1} {:>8.2} {:>24} {:>9} {:>8} {:>6.3}",
        k,
        name,
        s.face.map_or("-".into(), |f| f.to_string()),
        s.yaw.to_degrees(),
        s.decision_s,
        format!("{:.3}, {:.3}, {:.3}", p[0], p[1], p[2]),
        err(s.position_error, 1000.0),
        err(s.angle_error, 180.0 / std::f64::consts::PI),
        s.iou
    );
}

/// The 4 × 4 row-major homogeneous transform of a pose.
fn matrix(p: &Pose) -> [[f64; 4]; 4] {
    let r = p.to_isometry().rotation.to_rotation_matrix().into_inner();
    let t = p.position;
    std::array::from_fn(|i| {
        if i < 3 {
            [r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        }
    })
}

fn write_outputs(
    dir: &Path,
    scene: &Scene,
    built: &[WallStone],
    summary: &serde_json::Value,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let stones: Vec<serde_json::Value> = built
        .iter()
        .map(|s| {
            let mut v = serde_json::to_value(s).unwrap_or_default();
            v["scan_to_world"] = serde_json::json!(matrix(&s.source_rest));
            v
        })
        .collect();
    let doc = serde_json::json!({ "summary": summary, "stones": stones });
    let text = serde_json::to_string_pretty(&doc).map_err(crate::msg)?;
    drystack::rock::write_atomic(&dir.join("wall.json"), text.as_bytes())
        .map_err(|e| drystack::report(&e))?;
    let site = scene.site();
    let goal = scene.goal().ok_or("the scene has no goal")?;
    let rocks: Vec<(Rock, Pose)> = scene.rocks().map(|(r, p)| (r.clone(), p)).collect();
    let meshes: Vec<drystack::env::observe::PlacedMesh> = rocks
        .iter()
        .map(|(r, p)| drystack::env::observe::PlacedMesh {
            mesh: r.shape(),
            com: r.com,
            pose: *p,
        })
        .collect();
    let scale = (1024.0 / site.rows.max(site.cols) as f64).max(1.0);
    let ground = scene.ground().map(|g| g.mesh());
    drystack::render::top_view_over(site, ground, &meshes, &goal, scale)
        .write_png(&dir.join("top.png"))
        .map_err(|e| drystack::report(&e))?;
    write_glb(&dir.join("wall.glb"), scene, built, &rocks)?;
    drystack::render::overhead_picture_on(site, &scene.overhead_map(), &goal, scale as usize)
        .write_png(&dir.join("overhead.png"))
        .map_err(|e| drystack::report(&e))?;
    Ok(())
}

/// wall.glb: the ground (if scanned) and each stone of the wall at its rest,
/// coloured by placing order (dark first, bright last); stones the scene held
/// before the wall are grey.
fn write_glb(
    path: &Path,
    scene: &Scene,
    built: &[WallStone],
    rocks: &[(Rock, Pose)],
) -> Result<(), String> {
    use drystack::render::glb::{glb_bytes, mesh_frame, GlbMesh};
    let first = rocks.len() - built.len();
    let linear = |c: [u8; 3]| {
        let [r, g, b] = c.map(|x| (f32::from(x) / 255.0).powf(2.2));
        [r, g, b, 1.0]
    };
    let identity = Pose {
        position: [0.0; 3],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
    let mut meshes: Vec<GlbMesh> = Vec::with_capacity(rocks.len() + 1);
    if let Some(g) = scene.ground() {
        meshes.push(GlbMesh {
            name: "ground",
            mesh: g.mesh(),
            frame: identity,
            colour: linear([168, 148, 115]),
        });
    }
    for (k, (rock, pose)) in rocks.iter().enumerate() {
        let colour = match k.checked_sub(first) {
            Some(order) => linear(drystack::render::colormap(
                order as f64 / (built.len().max(2) - 1) as f64,
            )),
            None => [0.5, 0.5, 0.5, 1.0],
        };
        meshes.push(GlbMesh {
            name: &rock.name,
            mesh: &rock.mesh,
            frame: mesh_frame(pose, rock.com),
            colour,
        });
    }
    let bytes = glb_bytes(&meshes).map_err(|e| drystack::report(&e))?;
    drystack::rock::write_atomic(path, &bytes).map_err(|e| drystack::report(&e))
}
