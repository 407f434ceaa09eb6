//! The command line on scanned stones: `inspect`, `drop --mesh` and `wall`.

use crate::cli::run_line;
use crate::common::*;

#[test]
fn inspect_and_drop_take_scans_in_their_own_units() {
    let Some(dir) = fixtures_dir() else { return };
    let dir = dir.join("scanned");
    let e34 = dir.join("stone_E34_mm.ply");
    let open = dir.join("stone_A13_mm_open.ply");
    let out = drystack(&[
        "inspect",
        e34.to_str().unwrap(),
        open.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["units"], "mm");
    // trimesh: 9.8016 kg at 2 700 kg/m³, volume over hull volume 0.803.
    let mass = rows[0]["solid"]["mass"].as_f64().unwrap();
    assert!((mass - 9.8016).abs() < 1e-3, "{mass}");
    let ratio = rows[0]["solid"]["hull_ratio"].as_f64().unwrap();
    assert!((ratio - 0.803).abs() < 1e-3, "{ratio}");
    assert!(rows[1]["solid"].is_null());
    assert!(rows[1]["defects"]["non_manifold"].as_u64().unwrap() > 0);
    // Text, and the wrong units refused with the fix.
    let (ok, err) = run_line(&format!("inspect {} --units m", e34.display()));
    assert!(!ok && err.contains("units mm"), "{err}");
    let (ok, err) = run_line(&format!("inspect {} --units inch", e34.display()));
    assert!(!ok && err.contains("m, mm or auto"), "{err}");

    let out = drystack(&[
        "drop",
        "--mesh",
        e34.to_str().unwrap(),
        "--x",
        "0",
        "--y",
        "0",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let z = v["final_pose"]["position"][2].as_f64().unwrap();
    // The centre of mass rests above the ground, below the stone's largest extent.
    assert!(z > 0.0 && z < 0.31, "{z}");
    let (ok, err) = run_line(&format!("drop --mesh {} --x 0 --y 0", open.display()));
    assert!(!ok && err.contains("not closed"), "{err}");
}

/// stone_E34_mm placed alone by `wall` on the ground `ground` (its options),
/// one face, proposal and yaw: the height its centre of mass rests at, m,
/// and the command's output.
fn rest_height(dir: &std::path::Path, ground: &[&str]) -> (f64, String) {
    let stone = dir.join("stone_E34_mm.ply");
    let mut args = vec!["wall", "--rocks", stone.to_str().unwrap()];
    args.extend_from_slice(ground);
    args.extend(["--faces", "1", "--candidates", "1", "--yaws", "1", "--json"]);
    let out = drystack(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let stone: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    (stone["rest"]["position"][2].as_f64().unwrap(), text)
}

#[test]
fn wall_places_scans_and_writes_their_transforms() {
    let Some(dir) = fixtures_dir() else { return };
    let dir = dir.join("scanned");
    let out_dir = std::env::temp_dir().join(format!("drystack-wall-{}", std::process::id()));
    let stone_0 = dir.join("stone_0.ply");
    let out = drystack(&[
        "wall",
        "--rocks",
        stone_0.to_str().unwrap(),
        dir.join("stone_E34_mm.ply").to_str().unwrap(),
        "--site",
        "1.0,0.6",
        "--faces",
        "2",
        "--candidates",
        "2",
        "--yaws",
        "2",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert_eq!(lines[0]["name"], "stone_0");
    let summary = &lines[2];
    assert_eq!(summary["stones"], 2);
    assert!(summary["iou"].as_f64().unwrap() > 0.0);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("wall.json")).unwrap()).unwrap();
    let m = &doc["stones"][1]["scan_to_world"];
    assert_eq!(m[3], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
    // The mm scan's transform is a rotation (unit rows) and puts it on the site.
    for i in 0..3 {
        let row: Vec<f64> = (0..3).map(|j| m[i][j].as_f64().unwrap()).collect();
        let n = row.iter().map(|x| x * x).sum::<f64>();
        assert!((n - 1.0).abs() < 1e-9, "{m}");
    }
    for f in ["top.png", "overhead.png"] {
        assert!(
            std::fs::metadata(out_dir.join(f)).unwrap().len() > 1000,
            "{f}"
        );
    }
    // On the scanned site as the ground: the stone rests on the landscape,
    // well above the flat ground.
    let landscape = dir.join("landscape_a.ply");
    let (z, text) = rest_height(&dir, &["--ground", landscape.to_str().unwrap()]);
    assert!(z > 0.1, "rests at z = {z} m: {text}");
    // The same site seen as points (its scan's vertices, an XYZ file) at
    // 20 mm cells: the stone again rests on the landscape.
    let cloud = out_dir.join("landscape_a.xyz");
    let scan = drystack::rock::read_surface(dir.join("landscape_a.ply"), drystack::rock::Units::M)
        .unwrap();
    let xyz: String = scan
        .vertices
        .iter()
        .map(|v| format!("{} {} {}\n", v[0], v[1], v[2]))
        .collect();
    std::fs::write(&cloud, format!("# x y z, m\n{xyz}")).unwrap();
    let (z_cloud, text) = rest_height(
        &dir,
        &[
            "--ground-points",
            cloud.to_str().unwrap(),
            "--ground-cell-mm",
            "20",
        ],
    );
    assert!(z_cloud > 0.1, "rests at z = {z_cloud} m: {text}");
    // Both grounds at once, or a cloud too small for its cells, are refused.
    let out = drystack(&[
        "wall",
        "--rocks",
        stone_0.to_str().unwrap(),
        "--ground",
        dir.join("landscape_a.ply").to_str().unwrap(),
        "--ground-points",
        cloud.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let out = drystack(&[
        "wall",
        "--rocks",
        stone_0.to_str().unwrap(),
        "--ground-points",
        cloud.to_str().unwrap(),
        "--ground-cell-mm",
        "5000",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("landscape_a.xyz") && err.contains("cells"),
        "{err}"
    );
    // A named file that is not a closed stone is refused, naming it.
    let open = dir.join("stone_A13_mm_open.ply");
    let out = drystack(&["wall", "--rocks", open.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("stone_A13_mm_open.ply"), "{err}");
    let out = drystack(&[
        "wall",
        "--rocks",
        stone_0.to_str().unwrap(),
        "--height",
        "-1",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--height"));
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn wall_pile_chooses_the_order_and_reports_the_contact_graph() {
    let Some(dir) = fixtures_dir() else { return };
    let dir = dir.join("scanned");
    let out = drystack(&[
        "wall",
        "--pile",
        dir.join("stone_0.ply").to_str().unwrap(),
        dir.join("slab_A0_mm.ply").to_str().unwrap(),
        dir.join("stone_E34_mm.ply").to_str().unwrap(),
        "--site",
        "1.2,0.6",
        "--faces",
        "2",
        "--candidates",
        "2",
        "--yaws",
        "2",
        "--keep",
        "2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4, "{text}");
    let names = ["stone_0", "slab_A0_mm", "stone_E34_mm"];
    let mut order: Vec<u64> = lines[..3]
        .iter()
        .map(|l| {
            let k = l["pile_index"].as_u64().unwrap();
            assert_eq!(l["name"], names[k as usize], "{l}");
            k
        })
        .collect();
    order.sort_unstable();
    assert_eq!(order, vec![0, 1, 2], "{text}");
    let summary = &lines[3];
    assert_eq!(summary["stones"], 3);
    let (touching, group) = (
        summary["touching"].as_u64().unwrap(),
        summary["largest_group"].as_u64().unwrap(),
    );
    assert!(
        group <= 3 && touching <= 3 && (group == 1 || touching >= group),
        "{summary}"
    );
    // --pile and --rocks are one or the other.
    let out = drystack(&[
        "wall",
        "--pile",
        dir.join("stone_0.ply").to_str().unwrap(),
        "--rocks",
        dir.join("stone_0.ply").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pile"));
}

/// `wall --out` on a scanned ground writes wall.glb, which reads back as a
/// glTF with the ground's and the stone's meshes whole and the stone's node
/// at its rest; top.png draws the ground under it.
#[test]
fn wall_writes_a_gltf_of_the_ground_and_the_stones_and_draws_the_ground() {
    let Some(dir) = fixtures_dir() else { return };
    let dir = dir.join("scanned");
    let out_dir = std::env::temp_dir().join(format!("drystack-glb-{}", std::process::id()));
    let (stone, landscape) = (dir.join("stone_E34_mm.ply"), dir.join("landscape_a.ply"));
    let out = drystack(&[
        "wall",
        "--rocks",
        stone.to_str().unwrap(),
        "--ground",
        landscape.to_str().unwrap(),
        "--faces",
        "1",
        "--candidates",
        "1",
        "--yaws",
        "1",
        "--out",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(out_dir.join("wall.glb")).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.as_deref().unwrap();
    let rock = drystack::rock::Rock::from_scan(&stone, &Default::default()).unwrap();
    let ground = drystack::rock::read_surface(&landscape, drystack::rock::Units::Auto).unwrap();
    let scene = gltf.default_scene().unwrap();
    let root = scene.nodes().next().unwrap();
    let nodes: Vec<gltf::Node> = root.children().collect();
    assert_eq!(nodes.len(), 2, "the ground and one stone");
    let vertices = |n: &gltf::Node| -> Vec<[f32; 3]> {
        let prim = n.mesh().unwrap().primitives().next().unwrap();
        prim.reader(|_| Some(blob))
            .read_positions()
            .unwrap()
            .collect()
    };
    assert_eq!(nodes[0].name(), Some("ground"));
    assert_eq!(vertices(&nodes[0]).len(), ground.vertices.len());
    assert_eq!(vertices(&nodes[1]).len(), rock.mesh.vertices.len());
    let tris = nodes[1].mesh().unwrap().primitives().next().unwrap();
    let indices: Vec<u32> = tris
        .reader(|_| Some(blob))
        .read_indices()
        .unwrap()
        .into_u32()
        .collect();
    assert_eq!(indices.len(), 3 * rock.mesh.triangles.len());
    // The stone's node puts its mesh where wall.json says it rests.
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("wall.json")).unwrap()).unwrap();
    let rest: drystack::bullet::Pose =
        serde_json::from_value(doc["stones"][0]["rest"].clone()).unwrap();
    let frame = drystack::render::glb::mesh_frame(&rest, rock.com);
    let (t, q, _) = nodes[1].transform().decomposed();
    for k in 0..3 {
        assert!(
            (f64::from(t[k]) - frame.position[k]).abs() < 1e-5,
            "{t:?} against {frame:?}"
        );
    }
    for k in 0..4 {
        assert!(
            (f64::from(q[k]) - frame.orientation_xyzw[k]).abs() < 1e-6,
            "{q:?} against {frame:?}"
        );
    }
    // The mesh's centre of mass, through the node's transform, is the rest position.
    let iso = frame.to_isometry();
    let c = iso * nalgebra::Point3::from(rock.com);
    assert!((0..3).all(|k| (c[k] - rest.position[k]).abs() < 1e-9));
    // top.png: the ground's shading covers the site, not the flat ground's colour.
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(out_dir.join("top.png")).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let flat = [140u8, 153, 133];
    let pixels = buf[..info.buffer_size()].chunks(3);
    let (n, on_flat) = pixels.fold((0, 0), |(n, f), p| (n + 1, f + usize::from(p == flat)));
    assert!(
        on_flat * 4 < n,
        "{on_flat} of {n} pixels show the flat ground"
    );
}
