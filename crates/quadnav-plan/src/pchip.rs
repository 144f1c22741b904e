//! PCHIP interpolation (Fritsch & Carlson 1980, with the three-point end slopes of Moler's
//! `pchip`, as SciPy's `PchipInterpolator`): per axis, parametrized by cumulative chord length.
//! On every interval each coordinate stays between its two knot values, so the curve never
//! overshoots the waypoints (SPEC §6) and each piece lies inside the box spanned by its knots.

use nalgebra::Vector3;

/// Knots closer than this (m) are merged before interpolation.
pub const MIN_KNOT_GAP: f64 = 1e-9;

/// A PCHIP curve through 3-D waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Pchip {
    /// Chord-length parameter of each knot, m (starts at 0).
    u: Vec<f64>,
    /// Knots, m.
    p: Vec<Vector3<f64>>,
    /// dp/du at each knot (per axis, dimensionless).
    d: Vec<Vector3<f64>>,
}

/// Fritsch–Carlson slopes for values `y` at parameters with interval widths `h` (all > 0).
pub fn pchip_slopes(h: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let delta: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    if n == 2 {
        return vec![delta[0]; 2];
    }
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        let (d0, d1) = (delta[k - 1], delta[k]);
        if d0 * d1 > 0.0 {
            // Weighted harmonic mean (Fritsch & Butland), keeps the piece monotone.
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            d[k] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    d[0] = end_slope(h[0], h[1], delta[0], delta[1]);
    d[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
    d
}

/// Non-centred three-point end slope, limited to keep the end piece shape-preserving.
fn end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if d.signum() != m0.signum() || m0 == 0.0 {
        0.0
    } else if m0.signum() != m1.signum() && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}

/// Waypoints with consecutive near-duplicates ( < [`MIN_KNOT_GAP`] ) removed.
pub fn dedup(points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(points.len());
    for p in points {
        if out.last().is_none_or(|q| (p - q).norm() >= MIN_KNOT_GAP) {
            out.push(*p);
        }
    }
    out
}

impl Pchip {
    /// Through `points` (deduplicated first). `None` with fewer than two distinct points.
    pub fn new(points: &[Vector3<f64>]) -> Option<Self> {
        let p = dedup(points);
        if p.len() < 2 {
            return None;
        }
        let h: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let mut u = vec![0.0];
        for hk in &h {
            u.push(u[u.len() - 1] + hk);
        }
        let mut d = vec![Vector3::zeros(); p.len()];
        for axis in 0..3 {
            let y: Vec<f64> = p.iter().map(|q| q[axis]).collect();
            for (k, s) in pchip_slopes(&h, &y).into_iter().enumerate() {
                d[k][axis] = s;
            }
        }
        Some(Self { u, p, d })
    }

    /// Knots, m.
    pub fn knots(&self) -> &[Vector3<f64>] {
        &self.p
    }

    /// Total chord length (the parameter range), m.
    pub fn chord_length(&self) -> f64 {
        self.u[self.u.len() - 1]
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.p.len() - 1
    }

    /// Point on interval `k` at local fraction `f` ∈ [0, 1].
    pub fn eval_in(&self, k: usize, f: f64) -> Vector3<f64> {
        let h = self.u[k + 1] - self.u[k];
        let (f2, f3) = (f * f, f * f * f);
        let h00 = 2.0 * f3 - 3.0 * f2 + 1.0;
        let h10 = f3 - 2.0 * f2 + f;
        let h01 = -2.0 * f3 + 3.0 * f2;
        let h11 = f3 - f2;
        self.p[k] * h00 + self.d[k] * (h10 * h) + self.p[k + 1] * h01 + self.d[k + 1] * (h11 * h)
    }

    /// Point at chord parameter `u` (clamped to the curve), m.
    pub fn eval(&self, u: f64) -> Vector3<f64> {
        let u = u.clamp(0.0, self.chord_length());
        let k = self
            .u
            .partition_point(|&x| x <= u)
            .saturating_sub(1)
            .min(self.intervals() - 1);
        let h = self.u[k + 1] - self.u[k];
        self.eval_in(k, (u - self.u[k]) / h)
    }

    /// Dense samples of interval `k`, both ends included, at most `spacing` (m of chord) apart.
    pub fn sample_interval(&self, k: usize, spacing: f64) -> Vec<Vector3<f64>> {
        let h = self.u[k + 1] - self.u[k];
        let n = ((h / spacing).ceil() as usize).max(1);
        (0..=n)
            .map(|j| {
                if j == n {
                    self.p[k + 1]
                } else {
                    self.eval_in(k, j as f64 / n as f64)
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collinear_knots_give_a_straight_line() {
        let pts = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 2.0, 0.5),
            Vector3::new(3.0, 6.0, 1.5),
        ];
        let c = Pchip::new(&pts).expect("distinct");
        for j in 0..=20 {
            let u = c.chord_length() * j as f64 / 20.0;
            let p = c.eval(u);
            assert!((p - pts[2] * (u / c.chord_length())).norm() < 1e-12);
        }
    }

    #[test]
    fn extremum_knot_has_zero_slope() {
        let d = pchip_slopes(&[1.0, 1.0], &[0.0, 1.0, 0.0]);
        assert_eq!(d[1], 0.0);
        assert!(Pchip::new(&[Vector3::zeros(), Vector3::zeros()]).is_none());
    }
}
