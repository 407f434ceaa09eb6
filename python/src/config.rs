//! The environment's options from Python keywords: every `EnvConfig`
//! field, with the thesis's evaluation setting by default, checked.

use crate::{invalid, rock_set, triangle_indices};
use drystack::bullet::PhysicsMode;
use drystack::env::ground::{height_field, Ground};
use drystack::env::{EnvConfig, PlacementNoise, RewardMetric, Site};
use drystack::rock::{RockSet, TriMesh};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The keywords [`make_config`] takes, in the order errors list them.
pub(crate) const OPTIONS: [&str; 16] = [
    "episode_length",
    "goal_ratio",
    "reward",
    "reward_scale",
    "physics",
    "rocks",
    "reference_heights",
    "place_time_limit",
    "velocity_threshold",
    "min_contacts",
    "smooth_placing",
    "site",
    "ground",
    "ground_points",
    "ground_cell",
    "placement_noise",
];

/// `value` as a `T`, or an error naming the option and what it needs.
fn get<'py, T: FromPyObject<'py>>(key: &str, value: &Bound<'py, PyAny>, what: &str) -> PyResult<T> {
    value
        .extract()
        .map_err(|_| invalid(format!("{key} must be {what}")))
}

/// A positive finite length or speed.
fn positive(key: &str, x: f64, unit: &str) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(format!("{key} must be > 0 {unit}, got {x}")))
    }
}

/// An (n, 3) float64 array as points.
fn points_of(key: &str, value: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let array: PyReadonlyArray2<'_, f64> = get(key, value, "an (n, 3) float64 array")?;
    let a = array.as_array();
    if a.ncols() != 3 {
        return Err(invalid(format!(
            "{key} is {:?}: it needs 3 columns",
            a.dim()
        )));
    }
    if let Some(k) = a.iter().position(|v| !v.is_finite()) {
        return Err(invalid(format!("{key}: coordinate {k} is not finite")));
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// A site: "thesis", a scale factor of the thesis's site, or a dict of
/// `pixel` (m), `rows`, `cols`, `object_pixels` and `max_z` (m), each
/// defaulting to the thesis's.
fn site_of(value: &Bound<'_, PyAny>) -> PyResult<Site> {
    if let Ok(name) = value.extract::<String>() {
        return match name.as_str() {
            "thesis" => Ok(Site::THESIS),
            other => Err(invalid(format!(
                "site {other:?}: the named site is \"thesis\""
            ))),
        };
    }
    let site = if let Ok(factor) = value.extract::<f64>() {
        Site::scaled(positive("site (a scale factor)", factor, "")?)
    } else if let Ok(d) = value.downcast::<PyDict>() {
        let mut site = Site::THESIS;
        for (k, v) in d.iter() {
            let key: String = get("site's keys", &k, "str")?;
            match key.as_str() {
                "pixel" => site.pixel = get("site pixel", &v, "a float (m)")?,
                "rows" => site.rows = get("site rows", &v, "an int")?,
                "cols" => site.cols = get("site cols", &v, "an int")?,
                "object_pixels" => site.object_pixels = get("site object_pixels", &v, "an int")?,
                "max_z" => site.max_z = get("site max_z", &v, "a float (m)")?,
                other => {
                    return Err(invalid(format!(
                        "unknown site key {other:?} (pixel, rows, cols, object_pixels, max_z)"
                    )))
                }
            }
        }
        site
    } else {
        return Err(invalid(
            "site must be \"thesis\", a scale factor or a dict of pixel, rows, cols, \
             object_pixels and max_z"
                .into(),
        ));
    };
    site.check()
        .map_err(|e| invalid(format!("site: {}", drystack::report(&e))))?;
    Ok(site)
}

/// A ground from `(vertices, triangles)`: (n, 3) float64 m in the world
/// frame and (m, 3) int64 indices; open surfaces are fine.
fn ground_mesh(value: &Bound<'_, PyAny>) -> PyResult<TriMesh> {
    let (v, t): (Bound<'_, PyAny>, Bound<'_, PyAny>) = get(
        "ground",
        value,
        "a (vertices, triangles) pair of (n, 3) float64 and (m, 3) int64 arrays",
    )?;
    let vertices = points_of("ground vertices", &v)?;
    let tri: PyReadonlyArray2<'_, i64> = get("ground triangles", &t, "an (m, 3) int64 array")?;
    let tri = tri.as_array();
    if tri.ncols() != 3 || tri.nrows() == 0 {
        return Err(invalid(format!(
            "ground triangles are {:?}: they need 3 columns and a row",
            tri.dim()
        )));
    }
    let triangles = triangle_indices(tri, vertices.len(), "ground triangle")?;
    Ok(TriMesh {
        vertices,
        triangles,
    })
}

/// The configuration from the keywords of `options` (any of [`OPTIONS`];
/// the thesis's evaluation setting for those left out).
pub(crate) fn make_config(options: Option<&Bound<'_, PyDict>>) -> PyResult<EnvConfig> {
    let mut config = EnvConfig::default();
    let (mut ground_points, mut ground_cell) = (None, 0.01);
    let mut ground = None;
    let Some(options) = options else {
        return Ok(config);
    };
    for (k, v) in options.iter() {
        let key: String = get("option names", &k, "str")?;
        if v.is_none() && key != "rocks" {
            continue;
        }
        match key.as_str() {
            "episode_length" => {
                config.episode_length = get(&key, &v, "an int")?;
                if config.episode_length == 0 {
                    return Err(invalid("episode_length must be at least 1".into()));
                }
            }
            "goal_ratio" => {
                let r: f64 = get(&key, &v, "a float")?;
                if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                    return Err(invalid(format!("goal_ratio must be in (0, 1], got {r}")));
                }
                config.goal_ratio = r;
            }
            "reward" => config.reward_metric = reward_of(&key, &v)?,
            "reward_scale" => {
                let s: f64 = get(&key, &v, "a float")?;
                if !s.is_finite() {
                    return Err(invalid(format!("reward_scale must be finite, got {s}")));
                }
                config.reward_scale = s;
            }
            "physics" => {
                let name: String = get(&key, &v, "\"exact\" or \"fast\"")?;
                let mode: PhysicsMode = name
                    .parse()
                    .map_err(|e: drystack::bullet::UnknownMode| invalid(e.to_string()))?;
                config.physics = mode.settings();
            }
            "rocks" => {
                config.rocks = if v.is_none() {
                    RockSet::standard().test()
                } else {
                    rock_set(&v)?
                };
            }
            "reference_heights" => config.reference_heights = get(&key, &v, "a bool")?,
            "place_time_limit" => {
                let s: f64 = get(&key, &v, "a float (s)")?;
                config.place.max_time = positive(&key, s, "s")?;
            }
            "velocity_threshold" => {
                let s: f64 = get(&key, &v, "a float (m/s)")?;
                config.place.velocity_threshold = positive(&key, s, "m/s")?;
            }
            "min_contacts" => config.place.min_contacts = get(&key, &v, "an int")?,
            "smooth_placing" => config.place.smooth = get(&key, &v, "a bool")?,
            "site" => config.site = site_of(&v)?,
            "ground" => ground = Some(ground_mesh(&v)?),
            "ground_points" => ground_points = Some(points_of(&key, &v)?),
            "ground_cell" => {
                let c: f64 = get(&key, &v, "a float (m)")?;
                ground_cell = positive(&key, c, "m")?;
            }
            "placement_noise" => config.placement_noise = noise_of(&key, &v)?,
            // As Python answers an unexpected keyword.
            other => {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "unknown environment option {other:?}; the options are {OPTIONS:?}"
                )))
            }
        }
    }
    config.ground = ground_of(ground, ground_points, ground_cell)?;
    Ok(config)
}

/// The `reward` option: the metric named iou, or, diou or dor.
fn reward_of(key: &str, v: &Bound<'_, PyAny>) -> PyResult<RewardMetric> {
    let name: String = get(key, v, "a str")?;
    Ok(match name.as_str() {
        "iou" => RewardMetric::Iou,
        "or" => RewardMetric::Or,
        "diou" => RewardMetric::Diou,
        "dor" => RewardMetric::Dor,
        other => {
            return Err(invalid(format!(
                "reward must be iou, or, diou or dor, got {other:?}"
            )))
        }
    })
}

/// The scanned ground of the `ground` (a mesh) or `ground_points` (a
/// cloud, made a height field of `cell` m cells) option; not both.
fn ground_of(
    ground: Option<TriMesh>,
    ground_points: Option<Vec<[f64; 3]>>,
    cell: f64,
) -> PyResult<Option<Ground>> {
    let mesh = match (ground, ground_points) {
        (Some(_), Some(_)) => return Err(invalid("give ground or ground_points, not both".into())),
        (Some(mesh), None) => Some(mesh),
        (None, Some(points)) => Some(
            height_field(&points, cell)
                .map_err(|e| invalid(format!("ground_points: {}", drystack::report(&e))))?,
        ),
        (None, None) => None,
    };
    mesh.map(|mesh| {
        Ground::new(mesh).map_err(|e| invalid(format!("ground: {}", drystack::report(&e))))
    })
    .transpose()
}

/// A placement-error model from `(position, yaw)` or `(position, yaw,
/// tilt)`: σ in m and rad, each finite and ≥ 0, the angles at most 45°
/// (the position's bound, a tenth of the site, is checked where the
/// environment is made).
pub(crate) fn noise_of(key: &str, value: &Bound<'_, PyAny>) -> PyResult<PlacementNoise> {
    let what = "a (position m, yaw rad[, tilt rad]) tuple of floats";
    let sigmas: Vec<f64> = get(key, value, what)?;
    let noise = match sigmas[..] {
        [position, yaw] => PlacementNoise {
            position,
            yaw,
            tilt: 0.0,
        },
        [position, yaw, tilt] => PlacementNoise {
            position,
            yaw,
            tilt,
        },
        _ => return Err(invalid(format!("{key} must be {what}, got {sigmas:?}"))),
    };
    noise
        .validate(f64::INFINITY)
        .map_err(|e| invalid(format!("{key}: {e}")))?;
    Ok(noise)
}

/// A site as a dict of its fields (what `site=` takes back).
pub(crate) fn site_dict<'py>(py: Python<'py>, site: &Site) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("pixel", site.pixel)?;
    d.set_item("rows", site.rows)?;
    d.set_item("cols", site.cols)?;
    d.set_item("object_pixels", site.object_pixels)?;
    d.set_item("max_z", site.max_z)?;
    Ok(d)
}

/// The site for stones up to `stone` m across on a `width` × `depth` m
/// (x × y) site, seen with `object_pixels` px a stone: a dict for `site=`
/// (as the C API's `drystack_site_for_stones`).
#[pyfunction]
#[pyo3(signature = (width, depth, stone, object_pixels=32))]
pub(crate) fn site_for_stones<'py>(
    py: Python<'py>,
    width: f64,
    depth: f64,
    stone: f64,
    object_pixels: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let site = Site::for_stones(width, depth, stone, object_pixels)
        .map_err(|e| invalid(drystack::report(&e)))?;
    site_dict(py, &site)
}

/// The site of a dict from [`site_dict`] (or `None`: the thesis's).
pub(crate) fn site_arg(value: Option<&Bound<'_, PyAny>>) -> PyResult<Site> {
    match value {
        None => Ok(Site::THESIS),
        Some(v) if v.is_none() => Ok(Site::THESIS),
        Some(v) => site_of(v),
    }
}
