//! `extract_outline` on real 2D point sets from `../shared/data/curve2d`
//! (StretchDenoise samples: noisy closed curves). Skips when the data is absent.

use std::path::PathBuf;

use glam::DVec2;
use xsect::geometry::{extract_outline, ExtractParams};

fn load(name: &str) -> Option<Vec<DVec2>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/curve2d/stretchdenoise")
        .join(name);
    let Ok(text) = std::fs::read_to_string(&p) else {
        eprintln!("SKIP: {} not found", p.display());
        return None;
    };
    Some(
        text.lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace().map(|t| t.parse::<f64>());
                match (it.next(), it.next()) {
                    (Some(Ok(x)), Some(Ok(y))) => Some(DVec2::new(x, y)),
                    _ => None,
                }
            })
            .collect(),
    )
}

fn area(p: &[DVec2]) -> f64 {
    (0..p.len())
        .map(|i| p[i].perp_dot(p[(i + 1) % p.len()]))
        .sum::<f64>()
        * 0.5
}

#[test]
fn noisy_circle_gives_one_round_loop_through_the_band() {
    let Some(pts) = load("Circle0.txt") else {
        return;
    };
    let o = extract_outline(&pts, &ExtractParams::default());
    assert_eq!(o.loops.len(), 1, "{o:?}");
    let l = &o.loops[0];
    assert!(l.closed && !l.hole);
    let c = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let radii: Vec<f64> = pts.iter().map(|p| p.distance(c)).collect();
    let (lo, hi) = radii
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    let curve = l.spline.sample(500);
    for q in &curve {
        let r = q.distance(c);
        assert!(
            r > lo && r < hi,
            "curve point at radius {r} outside the band [{lo}, {hi}]"
        );
    }
    // the curve runs through the middle of the band: mean radius near the
    // points' mean radius
    let mean_pts = radii.iter().sum::<f64>() / radii.len() as f64;
    let mean_curve = curve.iter().map(|q| q.distance(c)).sum::<f64>() / curve.len() as f64;
    assert!(
        (mean_curve - mean_pts).abs() < 0.1 * (hi - lo),
        "{mean_curve} vs {mean_pts}"
    );
    assert!(
        area(&l.feature_points) > 0.0,
        "outer loop counter-clockwise"
    );
}
