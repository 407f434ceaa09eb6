//! The thesis's rewards and metrics (stackrl's `Rewarder`): IoU, OR, DIoU,
//! DOR and the average discount AD, as pure functions of maps, poses and the
//! goal.

use super::goal::Goal;
use super::site::Site;
use crate::bullet::Pose;

/// Translation scale of the discount at the thesis's site, m: the object
/// map's side ([`Site::object_side`] at any site).
pub const DISCOUNT_DISTANCE: f64 = 0.125;
/// Exponent of both discount factors (the thesis's c_x = c_θ = 2).
pub const DISCOUNT_EXPONENT: i32 = 2;

/// Translation (m) and rotation (rad) between two poses.
///
/// The rotation is the true angle of the relative rotation,
/// 2·acos(min(|w|, 1)). The reference writes 2·acos(min(w, 1)), which for
/// w < 0 (the same rotation with the opposite quaternion sign) would give
/// 2π − θ; PyBullet's `getDifferenceQuaternion` already flips to the nearer
/// sign, so the two agree except on rounding. `w` is computed as the
/// reference computes it ([`relative_w`]).
pub fn pose_distance(a: &Pose, b: &Pose) -> (f64, f64) {
    let d = (0..3)
        .map(|k| (a.position[k] - b.position[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    (d, 2.0 * relative_w(a, b).abs().min(1.0).acos())
}

/// The scalar part of the rotation from `a` to `b`, computed as the
/// reference computes it: PyBullet's `getDifferenceQuaternion` runs in single
/// precision (Bullet3Common's b3Quaternion), takes the nearer sign of `b`,
/// and multiplies `a⁻¹·b`. Matching it keeps the AD metric equal to the
/// original's to 1e-9 instead of 1e-7.
pub fn relative_w(a: &Pose, b: &Pose) -> f64 {
    let q0 = a.orientation_xyzw.map(|x| x as f32);
    let mut q1 = b.orientation_xyzw.map(|x| x as f32);
    // b3Quaternion::nearest: keep q1 or −q1, whichever is closer to q0.
    let diff: f32 = (0..4).map(|k| (q0[k] - q1[k]) * (q0[k] - q1[k])).sum();
    let sum: f32 = (0..4).map(|k| (q0[k] + q1[k]) * (q0[k] + q1[k])).sum();
    if diff >= sum {
        q1 = q1.map(|x| -x);
    }
    let [x0, y0, z0, w0] = q0;
    let [x1, y1, z1, w1] = q1;
    // w of (−x0, −y0, −z0, w0)·(x1, y1, z1, w1), in b3Quaternion's operand order.
    let w = w0 * w1 - (-x0) * x1 - (-y0) * y1 - (-z0) * z1;
    f64::from(w)
}

/// The discount μ = max(0, 1 − (Δx/0.125)²) · max(0, 1 − (Δθ/π)²) of a rock
/// that moved by `dx` (m) and turned by `dtheta` (rad) since it was placed,
/// at the thesis's site.
pub fn discount(dx: f64, dtheta: f64) -> f64 {
    discount_over(dx, dtheta, DISCOUNT_DISTANCE)
}

/// [`discount`] with translation scale `distance` (m; a site's object-map side).
pub fn discount_over(dx: f64, dtheta: f64, distance: f64) -> f64 {
    (1.0 - (dx / distance).powi(DISCOUNT_EXPONENT)).max(0.0)
        * (1.0 - (dtheta / std::f64::consts::PI).powi(DISCOUNT_EXPONENT)).max(0.0)
}

/// IoU = Σ min(o, g) / Σ max(o, g) over all pixels of the overhead map `o`
/// and the goal map (m), the goal filled to the site's [`Site::goal_z`].
pub fn iou(overhead: &[f64], goal: &Goal, site: &Site) -> f64 {
    let g = goal.map_at(site.goal_z());
    let inter: f64 = overhead.iter().zip(&g).map(|(o, g)| o.min(*g)).sum();
    let union: f64 = overhead.iter().zip(&g).map(|(o, g)| o.max(*g)).sum();
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// OR = Σ min(o, g) / Σ g: the share of the goal volume that is filled.
pub fn occupancy_ratio(overhead: &[f64], goal: &Goal, site: &Site) -> f64 {
    let g = goal.map_at(site.goal_z());
    let inter: f64 = overhead.iter().zip(&g).map(|(o, g)| o.min(*g)).sum();
    inter / g.iter().sum::<f64>()
}

/// Per-rock terms of the discounted metrics: b (centre of mass over the goal)
/// and μ, from each rock's placing pose and current pose.
pub fn rock_terms(placed: &[Pose], current: &[Pose], goal: &Goal, site: &Site) -> Vec<(bool, f64)> {
    placed
        .iter()
        .zip(current)
        .map(|(p, c)| {
            let (dx, dt) = pose_distance(p, c);
            let (u, v) = site.pixel_of(c.position[0], c.position[1]);
            (
                goal.contains(u, v),
                discount_over(dx, dt, site.object_side()),
            )
        })
        .collect()
}

/// AD_t = (1/t)·Σ μ over the t placed rocks (0 with none).
pub fn average_discount(placed: &[Pose], current: &[Pose], site: &Site) -> f64 {
    if placed.is_empty() {
        return 0.0;
    }
    placed
        .iter()
        .zip(current)
        .map(|(p, c)| {
            let (dx, dt) = pose_distance(p, c);
            discount_over(dx, dt, site.object_side())
        })
        .sum::<f64>()
        / placed.len() as f64
}

/// Σ b·μ over the rocks over the goal, and the number of rocks off it.
fn goal_terms(placed: &[Pose], current: &[Pose], goal: &Goal, site: &Site) -> (f64, usize) {
    rock_terms(placed, current, goal, site)
        .into_iter()
        .fold(
            (0.0, 0),
            |(s, n), (inside, mu)| if inside { (s + mu, n) } else { (s, n + 1) },
        )
}

/// DIoU_t = Σ b·μ / (T + Σ (1 − b)), with T the episode length.
pub fn discounted_iou(
    placed: &[Pose],
    current: &[Pose],
    goal: &Goal,
    episode_length: usize,
    site: &Site,
) -> f64 {
    let (inside, outside) = goal_terms(placed, current, goal, site);
    inside / (episode_length + outside) as f64
}

/// DOR_t = Σ b·μ / T.
pub fn discounted_occupancy(
    placed: &[Pose],
    current: &[Pose],
    goal: &Goal,
    episode_length: usize,
    site: &Site,
) -> f64 {
    goal_terms(placed, current, goal, site).0 / episode_length as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_true_angle_ignores_the_quaternion_sign() {
        let a = Pose::at([0.0; 3]);
        let half = std::f64::consts::FRAC_PI_8; // a rotation of π/4 about z
        let q = [0.0, 0.0, half.sin(), half.cos()];
        let b = Pose {
            position: [0.03, 0.04, 0.0],
            orientation_xyzw: q,
        };
        let c = Pose {
            position: [0.03, 0.04, 0.0],
            orientation_xyzw: q.map(|x| -x),
        };
        let (d1, t1) = pose_distance(&a, &b);
        let (d2, t2) = pose_distance(&a, &c);
        assert!((d1 - 0.05).abs() < 1e-15 && d1 == d2);
        // w is computed in single precision, as the reference does.
        assert!((t1 - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
        assert_eq!(t1, t2);
        let mu = discount(0.05, std::f64::consts::FRAC_PI_4);
        assert!((mu - (1.0 - 0.16) * (1.0 - 1.0 / 16.0)).abs() < 1e-12);
        assert_eq!(discount(0.2, 0.0), 0.0);
    }
}
