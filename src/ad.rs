//! Forward-mode dual numbers and small vector and quaternion helpers, so that a residual is
//! written once and evaluated in `f64` or with exact derivatives (the complete model's Jacobian).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A scalar the residual code can run on: `f64`, or a dual number carrying derivatives.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + std::fmt::Debug
{
    /// A constant.
    fn cst(v: f64) -> Self;
    /// The value part.
    fn val(self) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Absolute value (derivative sign(x)).
    fn abs(self) -> Self;
    /// Multiplication by a plain number.
    fn scale(self, k: f64) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// [`Quat::axes`] of `q`. Dual numbers override it with the chain rule over its 4 inputs:
    /// the same derivatives for a third of the arithmetic.
    fn quat_axes(q: [Self; 4]) -> [V3<Self>; 3] {
        axes_formula(q)
    }
    /// The tangent's derivative `d e3(p) / dp . dp` (see `model::full::d_tangent`). Dual numbers
    /// override it with the chain rule over its 8 inputs.
    fn quat_tangent_rate(p: [Self; 4], dp: [Self; 4]) -> V3<Self> {
        tangent_rate_formula(p, dp)
    }
}

/// The tangent's numerator `A3(q)`: `e3 = A3 / |q|^2`.
fn tangent_numerator<S: Real>([w, x, y, z]: [S; 4]) -> V3<S> {
    let two = |a: S| a + a;
    V3([two(x * z + w * y), two(y * z - w * x), w * w - x * x - y * y + z * z])
}

/// The rotation's columns `A(q) / |q|^2` written out (`A` quadratic in `q`).
fn axes_formula<S: Real>(q: [S; 4]) -> [V3<S>; 3] {
    let [w, x, y, z] = q;
    let n = w * w + x * x + y * y + z * z;
    let two = |a: S| a + a;
    let e1 = V3([(w * w + x * x - y * y - z * z) / n, two(x * y + w * z) / n, two(x * z - w * y) / n]);
    let e2 = V3([two(x * y - w * z) / n, (w * w - x * x + y * y - z * z) / n, two(y * z + w * x) / n]);
    let a3 = tangent_numerator(q);
    let e3 = V3([a3.0[0] / n, a3.0[1] / n, a3.0[2] / n]);
    [e1, e2, e3]
}

/// `d e3 / dp . dp` written out: `(dA3 - e3 dn) / n` with `n = |p|^2`.
fn tangent_rate_formula<S: Real>(p: [S; 4], dp: [S; 4]) -> V3<S> {
    let [w, x, y, z] = p;
    let [dw, dx, dy, dz] = dp;
    let two = |a: S| a + a;
    let n = w * w + x * x + y * y + z * z;
    let num = tangent_numerator(p);
    let dnum = V3([
        two(dx * z + x * dz + dw * y + w * dy),
        two(dy * z + y * dz - dw * x - w * dx),
        two(w * dw - x * dx - y * dy + z * dz),
    ]);
    let dn = two(w * dw + x * dx + y * dy + z * dz);
    dnum.mul(S::cst(1.0) / n).sub(num.mul(dn / (n * n)))
}

/// The gradients of the rotation's columns' numerators `A(q)`, `grad[column][component]` over
/// `(w, x, y, z)`, each linear in `q`.
fn axes_numerator_gradients([w, x, y, z]: [f64; 4]) -> [[[f64; 4]; 3]; 3] {
    let t = |a: f64| 2.0 * a;
    [
        [[t(w), t(x), -t(y), -t(z)], [t(z), t(y), t(x), t(w)], [-t(y), t(z), -t(w), t(x)]],
        [[-t(z), t(y), t(x), -t(w)], [t(w), -t(x), t(y), -t(z)], [t(x), t(w), t(z), t(y)]],
        [[t(y), t(z), t(w), t(x)], [-t(x), -t(w), t(z), t(y)], [t(w), -t(x), -t(y), t(z)]],
    ]
}

/// The Hessians of the tangent's numerators `A3(q)` (constant): `[component][k][m]`.
const TANGENT_NUMERATOR_HESSIANS: [[[f64; 4]; 4]; 3] = [
    // 2 (x z + w y)
    [[0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 2.0], [2.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]],
    // 2 (y z - w x)
    [[0.0, -2.0, 0.0, 0.0], [-2.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 2.0, 0.0]],
    // w^2 - x^2 - y^2 + z^2
    [[2.0, 0.0, 0.0, 0.0], [0.0, -2.0, 0.0, 0.0], [0.0, 0.0, -2.0, 0.0], [0.0, 0.0, 0.0, 2.0]],
];

/// A dual number of value `v` whose derivative is `sum_k g[k] x[k].d`.
#[inline(always)]
fn chain<const N: usize, const M: usize>(v: f64, g: &[f64; M], x: &[Dual<N>; M]) -> Dual<N> {
    let mut d = [0.0; N];
    for (gk, xk) in g.iter().zip(x) {
        if *gk != 0.0 {
            for (dd, xd) in d.iter_mut().zip(&xk.d) {
                *dd += gk * xd;
            }
        }
    }
    Dual { v, d }
}

impl Real for f64 {
    fn cst(v: f64) -> Self {
        v
    }
    fn val(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * k
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
}

/// A dual number `v + sum d_k eps_k` with `N` derivative directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const N: usize> {
    /// Value.
    pub v: f64,
    /// Derivatives.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The variable with value `v`, seeded with derivative `seed` in direction `k`.
    pub fn var(v: f64, k: usize, seed: f64) -> Self {
        let mut d = [0.0; N];
        d[k] = seed;
        Self { v, d }
    }
    fn map(self, v: f64, dv: f64) -> Self {
        let mut d = self.d;
        d.iter_mut().for_each(|x| *x *= dv);
        Self { v, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.v += o.v;
        for k in 0..N {
            self.d[k] += o.d[k];
        }
        self
    }
}
impl<const N: usize> AddAssign for Dual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.v -= o.v;
        for k in 0..N {
            self.d[k] -= o.d[k];
        }
        self
    }
}
impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(-self.v, -1.0)
    }
}
impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = self.d[k] * o.v + o.d[k] * self.v;
        }
        Self { v: self.v * o.v, d }
    }
}
impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let v = self.v * inv;
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = (self.d[k] - v * o.d[k]) * inv;
        }
        Self { v, d }
    }
}

impl<const N: usize> Real for Dual<N> {
    fn cst(v: f64) -> Self {
        Self { v, d: [0.0; N] }
    }
    fn val(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        self.map(r, if r > 0.0 { 0.5 / r } else { 0.0 })
    }
    fn abs(self) -> Self {
        self.map(self.v.abs(), if self.v < 0.0 { -1.0 } else { 1.0 })
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self.map(self.v * k, k)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.map(e, e)
    }
    fn ln(self) -> Self {
        self.map(self.v.ln(), 1.0 / self.v)
    }
    fn quat_axes(q: [Self; 4]) -> [V3<Self>; 3] {
        // e = A / n: de/dq_k = (dA/dq_k - e dn/dq_k) / n, with dn/dq_k = 2 q_k.
        let p = q.map(|c| c.v);
        let e = axes_formula(p);
        let n = p.iter().map(|c| c * c).sum::<f64>();
        let grads = axes_numerator_gradients(p);
        std::array::from_fn(|col| {
            V3(std::array::from_fn(|c| {
                let v = e[col].0[c];
                let g: [f64; 4] = std::array::from_fn(|k| (grads[col][c][k] - v * 2.0 * p[k]) / n);
                chain(v, &g, &q)
            }))
        })
    }
    fn quat_tangent_rate(p: [Self; 4], dp: [Self; 4]) -> V3<Self> {
        // g = sum_k f_k dp_k with f = A3 / n: dg/d(dp_k) = f_k and
        // dg/dp_m = sum_k dp_k f_km, f_km = (A_km - f_m n_k - f n_km - f_k n_m) / n.
        let (pv, dv) = (p.map(|c| c.v), dp.map(|c| c.v));
        let value = tangent_rate_formula(pv, dv);
        let n = pv.iter().map(|c| c * c).sum::<f64>();
        let e3 = tangent_numerator(pv).0.map(|a| a / n);
        let grads = axes_numerator_gradients(pv)[2];
        let inputs: [Self; 8] = std::array::from_fn(|k| if k < 4 { dp[k] } else { p[k - 4] });
        V3(std::array::from_fn(|c| {
            let f = e3[c];
            let fk: [f64; 4] = std::array::from_fn(|k| (grads[c][k] - f * 2.0 * pv[k]) / n);
            let h = &TANGENT_NUMERATOR_HESSIANS[c];
            let g: [f64; 8] = std::array::from_fn(|i| {
                if i < 4 {
                    return fk[i];
                }
                let m = i - 4;
                (0..4)
                    .map(|k| {
                        let nkm = if k == m { 2.0 } else { 0.0 };
                        let fkm = (h[k][m] - fk[m] * 2.0 * pv[k] - f * nkm - fk[k] * 2.0 * pv[m]) / n;
                        dv[k] * fkm
                    })
                    .sum()
            });
            chain(value.0[c], &g, &inputs)
        }))
    }
}

/// A 3-vector over a [`Real`].
#[derive(Clone, Copy, Debug)]
pub struct V3<S>(pub [S; 3]);

// Named methods rather than std::ops: the operands mix vectors, scalars and plain numbers.
#[allow(clippy::should_implement_trait)]
impl<S: Real> V3<S> {
    /// The zero vector.
    pub fn zero() -> Self {
        V3([S::cst(0.0); 3])
    }
    /// From plain numbers.
    pub fn cst(v: [f64; 3]) -> Self {
        V3([S::cst(v[0]), S::cst(v[1]), S::cst(v[2])])
    }
    /// Component `k`.
    pub fn at(&self, k: usize) -> S {
        self.0[k]
    }
    /// Sum.
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
    /// Difference.
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
    /// Times a scalar.
    #[inline(always)]
    pub fn mul(self, k: S) -> Self {
        V3([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
    /// Times a plain number.
    #[inline(always)]
    pub fn scale(self, k: f64) -> Self {
        V3([self.0[0].scale(k), self.0[1].scale(k), self.0[2].scale(k)])
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> S {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// Cross product.
    pub fn cross(self, o: Self) -> Self {
        let [a, b, c] = self.0;
        let [x, y, z] = o.0;
        V3([b * z - c * y, c * x - a * z, a * y - b * x])
    }
    /// Euclidean norm.
    pub fn norm(self) -> S {
        self.dot(self).sqrt()
    }
    /// Value parts.
    pub fn val(self) -> [f64; 3] {
        [self.0[0].val(), self.0[1].val(), self.0[2].val()]
    }
}

/// A quaternion `(w, x, y, z)` over a [`Real`]; `p` maps body to inertial vectors.
#[derive(Clone, Copy, Debug)]
pub struct Quat<S>(pub [S; 4]);

// Named methods rather than std::ops: the operands mix vectors, scalars and plain numbers.
#[allow(clippy::should_implement_trait)]
impl<S: Real> Quat<S> {
    /// Hamilton product `self * o`.
    pub fn mul(self, o: Self) -> Self {
        let [a1, b1, c1, d1] = self.0;
        let [a2, b2, c2, d2] = o.0;
        Quat([
            a1 * a2 - b1 * b2 - c1 * c2 - d1 * d2,
            a1 * b2 + b1 * a2 + c1 * d2 - d1 * c2,
            a1 * c2 - b1 * d2 + c1 * a2 + d1 * b2,
            a1 * d2 + b1 * c2 - c1 * b2 + d1 * a2,
        ])
    }
    /// Conjugate.
    pub fn conj(self) -> Self {
        let [w, x, y, z] = self.0;
        Quat([w, -x, -y, -z])
    }
    /// Vector part.
    pub fn vec(self) -> V3<S> {
        V3([self.0[1], self.0[2], self.0[3]])
    }
    /// Squared norm.
    pub fn norm2(self) -> S {
        let [w, x, y, z] = self.0;
        w * w + x * x + y * y + z * z
    }
    /// The rotation `R(p / |p|)` as columns `[e1, e2, e3]` (body axes in inertial components).
    pub fn axes(self) -> [V3<S>; 3] {
        S::quat_axes(self.0)
    }
    /// Rotates a body vector to inertial components.
    pub fn rotate(self, v: V3<S>) -> V3<S> {
        rotate_by(&self.axes(), v)
    }
    /// Inertial vector to body components.
    pub fn unrotate(self, v: V3<S>) -> V3<S> {
        let [e1, e2, e3] = self.axes();
        V3([e1.dot(v), e2.dot(v), e3.dot(v)])
    }
}

/// A body vector in inertial components, by the rotation's columns `axes` (from
/// [`Quat::axes`]): where the axes are at hand, [`Quat::rotate`] without computing them again.
pub fn rotate_by<S: Real>(axes: &[V3<S>; 3], v: V3<S>) -> V3<S> {
    let [e1, e2, e3] = axes;
    e1.mul(v.0[0]).add(e2.mul(v.0[1])).add(e3.mul(v.0[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_derivatives_of_a_composite_function() {
        // f(x, y) = sqrt(x^2 + y) / (x - y) at (2, 3)
        let x = Dual::<2>::var(2.0, 0, 1.0);
        let y = Dual::<2>::var(3.0, 1, 1.0);
        let f = (x * x + y).sqrt() / (x - y);
        let g = |x: f64, y: f64| (x * x + y).sqrt() / (x - y);
        let h = 1e-6;
        assert!((f.v - g(2.0, 3.0)).abs() < 1e-15);
        assert!((f.d[0] - (g(2.0 + h, 3.0) - g(2.0 - h, 3.0)) / (2.0 * h)).abs() < 1e-8);
        assert!((f.d[1] - (g(2.0, 3.0 + h) - g(2.0, 3.0 - h)) / (2.0 * h)).abs() < 1e-8);
    }

    #[test]
    fn quaternion_axes_are_a_rotation() {
        let p = Quat([0.3f64, -0.5, 0.7, 0.2]);
        let [e1, e2, e3] = p.axes();
        assert!((e1.dot(e1) - 1.0).abs() < 1e-14 && e1.dot(e2).abs() < 1e-14);
        let c = e1.cross(e2);
        for k in 0..3 {
            assert!((c.0[k] - e3.0[k]).abs() < 1e-14);
        }
        let v = V3([0.1, 0.2, -0.3]);
        let back = p.unrotate(p.rotate(v));
        for k in 0..3 {
            assert!((back.0[k] - v.0[k]).abs() < 1e-14);
        }
    }

    /// Dual numbers with every direction mixed into every input, so that no zero hides a
    /// wrong partial.
    fn mixed_duals<const M: usize>(values: [f64; M], seed: u64) -> [Dual<6>; M] {
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        values.map(|v| Dual { v, d: std::array::from_fn(|_| next()) })
    }

    #[test]
    fn the_chain_rule_kernels_equal_the_formulas_in_dual_arithmetic() {
        // The formulas evaluated in dual arithmetic are the reference; the kernels must give
        // the same values and derivatives to round-off, on a quaternion of any norm.
        for (k, (p, dp)) in
            [([0.3, -0.5, 0.7, 0.2], [0.01, 0.2, -0.03, 0.4]), ([1.3, 0.1, -0.2, 0.9], [-0.5, 0.0, 0.3, 0.1])]
                .into_iter()
                .enumerate()
        {
            let (q, dq) = (mixed_duals(p, 1 + k as u64), mixed_duals(dp, 7 + k as u64));
            let (fast, slow) = (Dual::quat_axes(q), axes_formula(q));
            let (fast_rate, slow_rate) = (Dual::quat_tangent_rate(q, dq), tangent_rate_formula(q, dq));
            let pairs = fast.iter().zip(&slow).flat_map(|(a, b)| a.0.iter().zip(&b.0));
            for (a, b) in pairs.chain(fast_rate.0.iter().zip(&slow_rate.0)) {
                assert!((a.v - b.v).abs() < 1e-14, "{} against {}", a.v, b.v);
                for (x, y) in a.d.iter().zip(&b.d) {
                    assert!((x - y).abs() < 1e-13 * (1.0 + y.abs()), "{x} against {y}");
                }
            }
            // And the plain numbers take the formulas themselves.
            let plain = f64::quat_tangent_rate(p, dp);
            assert_eq!(plain.0, tangent_rate_formula(p, dp).0);
        }
    }
}
