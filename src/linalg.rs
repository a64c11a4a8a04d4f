//! Banded LU factorisation with partial pivoting.
//!
//! The box scheme couples only neighbouring nodes, so the Newton matrix of a cable with `n`
//! unknowns has a narrow band (lower and upper bandwidths of one or two node blocks). A banded
//! LU costs `O(n kl (kl + ku))` and beats a general sparse LU by a wide margin at this width.
//! Storage follows LAPACK's `gbtrf`: column-major, `2 kl + ku + 1` rows, the top `kl` rows kept
//! free for the fill that row interchanges bring.

/// A square band matrix in LAPACK band storage, with room for pivoting fill.
#[derive(Clone, Debug)]
pub struct BandMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    ld: usize,
    data: Vec<f64>,
}

impl BandMatrix {
    /// A zero `n x n` matrix with `kl` sub- and `ku` super-diagonals.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        let ld = 2 * kl + ku + 1;
        Self { n, kl, ku, ld, data: vec![0.0; ld * n] }
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Lower and upper bandwidths `(kl, ku)`.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// Sets every entry (and the fill area) to zero, keeping the allocation.
    pub fn clear(&mut self) {
        self.data.iter_mut().for_each(|v| *v = 0.0);
    }

    #[inline(always)]
    fn idx(&self, row: usize, col: usize) -> usize {
        // LAPACK: AB(kl + ku + i - j, j)
        (self.kl + self.ku + row - col) + col * self.ld
    }

    /// Where column `j`'s entries inside the band are stored: its first row `lo` and the range
    /// of `data` that holds rows `lo..`.
    fn column_span(&self, j: usize) -> (usize, std::ops::RangeInclusive<usize>) {
        let lo = j.saturating_sub(self.ku);
        let hi = (j + self.kl).min(self.n - 1);
        let start = self.idx(lo, j);
        (lo, start..=start + hi - lo)
    }

    /// Whether `(row, col)` lies inside the band.
    pub(crate) fn in_band(&self, row: usize, col: usize) -> bool {
        row < self.n && col < self.n && row <= col + self.kl && col <= row + self.ku
    }

    /// Adds `value` to entry `(row, col)`. Panics in debug builds outside the band: the pattern
    /// is fixed when the discretisation is built, so this is a programming error.
    #[inline(always)]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        debug_assert!(self.in_band(row, col), "({row},{col}) outside band");
        let k = self.idx(row, col);
        self.data[k] += value;
    }

    /// Entry `(row, col)`; zero outside the band.
    pub fn get(&self, row: usize, col: usize) -> f64 {
        if self.in_band(row, col) {
            self.data[self.idx(row, col)]
        } else {
            0.0
        }
    }

    /// `y = A x` (before factorisation).
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.n) {
            let lo = i.saturating_sub(self.kl);
            let hi = (i + self.ku).min(self.n - 1);
            *yi = (lo..=hi).map(|j| self.data[self.idx(i, j)] * x[j]).sum();
        }
    }

    /// Factorises in place (`A = P L U`). On a zero pivot returns the column where it occurred.
    pub fn factorize(&mut self, pivots: &mut Vec<usize>) -> Result<(), usize> {
        let n = self.n;
        let kl = self.kl;
        let kv = self.kl + self.ku;
        let ld = self.ld;
        pivots.clear();
        pivots.resize(n, 0);
        let a = &mut self.data;
        let mut ju = 0usize;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let colj = j * ld;
            // Pivot search in column j, rows j..=j+km.
            let mut jp = 0;
            let mut best = a[colj + kv].abs();
            for r in 1..=km {
                let v = a[colj + kv + r].abs();
                if v > best {
                    best = v;
                    jp = r;
                }
            }
            pivots[j] = j + jp;
            if best == 0.0 || !best.is_finite() {
                return Err(j);
            }
            ju = ju.max((j + self.ku + jp).min(n - 1));
            if jp != 0 {
                // Swap rows j and j+jp over columns j..=ju.
                for c in j..=ju {
                    let base = c * ld + kv;
                    let i1 = base + j - c;
                    let i2 = base + j + jp - c;
                    a.swap(i1, i2);
                }
            }
            let inv = 1.0 / a[colj + kv];
            for r in 1..=km {
                a[colj + kv + r] *= inv;
            }
            // Rank-one update of the columns right of j: contiguous axpys the compiler vectorises.
            let (left, right) = a.split_at_mut((j + 1) * ld);
            let l = &left[colj + kv + 1..colj + kv + 1 + km];
            for c in (j + 1)..=ju {
                let base = (c - j - 1) * ld + kv + j - c;
                let col = &mut right[base..base + km + 1];
                let pivot_row = col[0];
                if pivot_row != 0.0 {
                    for (d, &lv) in col[1..].iter_mut().zip(l) {
                        *d -= lv * pivot_row;
                    }
                }
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place with the factors from [`BandMatrix::factorize`].
    pub fn solve_in_place(&self, pivots: &[usize], b: &mut [f64]) {
        let n = self.n;
        let kl = self.kl;
        let kv = self.kl + self.ku;
        let ld = self.ld;
        let a = &self.data;
        for j in 0..n {
            let p = pivots[j];
            if p != j {
                b.swap(j, p);
            }
            let km = kl.min(n - 1 - j);
            let bj = b[j];
            if bj != 0.0 {
                let l = &a[j * ld + kv + 1..j * ld + kv + 1 + km];
                for (d, &lv) in b[j + 1..j + 1 + km].iter_mut().zip(l) {
                    *d -= lv * bj;
                }
            }
        }
        for j in (0..n).rev() {
            b[j] /= a[j * ld + kv];
            let bj = b[j];
            let reach = kv.min(j);
            let u = &a[j * ld + kv - reach..j * ld + kv];
            for (d, &uv) in b[j - reach..j].iter_mut().zip(u) {
                *d -= uv * bj;
            }
        }
    }

    /// Solves `A X = B` in place for many right-hand sides: `b` is row-major with `stride`
    /// columns, of which only the first `width` are touched (the rest must be zero). Rows are
    /// contiguous, so every elimination is an axpy over the columns.
    pub fn solve_many_in_place(&self, pivots: &[usize], b: &mut [f64], stride: usize, width: usize) {
        let n = self.n;
        let kl = self.kl;
        let kv = self.kl + self.ku;
        let ld = self.ld;
        let a = &self.data;
        for j in 0..n {
            let p = pivots[j];
            if p != j {
                for c in 0..width {
                    b.swap(j * stride + c, p * stride + c);
                }
            }
            let km = kl.min(n - 1 - j);
            let (head, tail) = b.split_at_mut((j + 1) * stride);
            let bj = &head[j * stride..j * stride + width];
            for r in 1..=km {
                let l = a[j * ld + kv + r];
                if l != 0.0 {
                    let row = &mut tail[(r - 1) * stride..(r - 1) * stride + width];
                    for (d, &s) in row.iter_mut().zip(bj) {
                        *d -= l * s;
                    }
                }
            }
        }
        for j in (0..n).rev() {
            let inv = 1.0 / a[j * ld + kv];
            let (head, tail) = b.split_at_mut(j * stride);
            let bj = &mut tail[..width];
            bj.iter_mut().for_each(|v| *v *= inv);
            let reach = kv.min(j);
            for i in 1..=reach {
                let u = a[j * ld + kv - i];
                if u != 0.0 {
                    let row = &mut head[(j - i) * stride..(j - i) * stride + width];
                    for (d, &s) in row.iter_mut().zip(bj.iter()) {
                        *d -= u * s;
                    }
                }
            }
        }
    }

    /// `Y += A X` for many columns (before factorisation): `x` and `y` row-major with `stride`
    /// columns, the first `width` of them used.
    pub fn mul_many_add(&self, x: &[f64], y: &mut [f64], stride: usize, width: usize) {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.kl);
            let hi = (i + self.ku).min(self.n - 1);
            let yi = &mut y[i * stride..i * stride + width];
            for j in lo..=hi {
                let v = self.data[self.idx(i, j)];
                if v != 0.0 {
                    for (d, &s) in yi.iter_mut().zip(&x[j * stride..j * stride + width]) {
                        *d += v * s;
                    }
                }
            }
        }
    }

    /// Row equilibration: `r[i] = 1 / max_j |A_ij c_j|` (1 for an empty row), for column weights `c`.
    pub fn row_scales(&self, c: &[f64], r: &mut [f64]) {
        r.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.n {
            let (lo, span) = self.column_span(j);
            for (ri, a) in r[lo..].iter_mut().zip(&self.data[span]) {
                let v = (a * c[j]).abs();
                if v > *ri {
                    *ri = v;
                }
            }
        }
        r.iter_mut().for_each(|v| *v = if *v > 0.0 { 1.0 / *v } else { 1.0 });
    }

    /// `A <- diag(r) A diag(c)`.
    pub fn scale(&mut self, r: &[f64], c: &[f64]) {
        for j in 0..self.n {
            let (lo, span) = self.column_span(j);
            for (a, ri) in self.data[span].iter_mut().zip(&r[lo..]) {
                *a *= ri * c[j];
            }
        }
    }

    /// `A <- A + a B`, `B` of the same size and bandwidths (unfactorised, both).
    pub fn add_scaled(&mut self, a: f64, other: &BandMatrix) {
        assert_eq!((self.n, self.kl, self.ku), (other.n, other.kl, other.ku), "band shapes differ");
        self.data.iter_mut().zip(&other.data).for_each(|(x, y)| *x += a * y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    #[test]
    fn solves_like_dense_lu_with_pivoting() {
        let (n, kl, ku) = (37, 5, 3);
        let mut seed = 7u64;
        let mut band = BandMatrix::zeros(n, kl, ku);
        let mut dense = nalgebra::DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                // Small diagonal forces pivoting.
                let v = if i == j { 1e-3 * lcg(&mut seed) } else { lcg(&mut seed) };
                band.add(i, j, v);
                dense[(i, j)] = v;
            }
        }
        let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
        let mut x = b.clone();
        let mut piv = Vec::new();
        band.factorize(&mut piv).unwrap();
        band.solve_in_place(&piv, &mut x);
        let xd = dense.clone().lu().solve(&nalgebra::DVector::from_vec(b.clone())).unwrap();
        for i in 0..n {
            assert!((x[i] - xd[i]).abs() < 1e-9 * (1.0 + xd[i].abs()), "{i}: {} {}", x[i], xd[i]);
        }
    }

    #[test]
    fn reports_singular_column() {
        let mut band = BandMatrix::zeros(3, 1, 1);
        band.add(0, 0, 1.0);
        band.add(1, 1, 1.0);
        let mut piv = Vec::new();
        assert_eq!(band.factorize(&mut piv), Err(2));
    }

    #[test]
    fn many_right_hand_sides_match_one_at_a_time() {
        let (n, kl, ku, stride, width) = (23, 4, 2, 7, 5);
        let mut seed = 11u64;
        let mut band = BandMatrix::zeros(n, kl, ku);
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = if i == j { 1e-3 * lcg(&mut seed) } else { lcg(&mut seed) };
                band.add(i, j, v);
            }
        }
        let mut x = vec![0.0; n * stride];
        for i in 0..n {
            for c in 0..width {
                x[i * stride + c] = lcg(&mut seed);
            }
        }
        let mut ax = vec![0.0; n * stride];
        band.mul_many_add(&x, &mut ax, stride, width);
        let mut fact = band.clone();
        let mut piv = Vec::new();
        fact.factorize(&mut piv).unwrap();
        let mut solved = ax.clone();
        fact.solve_many_in_place(&piv, &mut solved, stride, width);
        for c in 0..width {
            let col: Vec<f64> = (0..n).map(|i| x[i * stride + c]).collect();
            let mut one = vec![0.0; n];
            band.mul_vec(&col, &mut one);
            for i in 0..n {
                assert!((one[i] - ax[i * stride + c]).abs() < 1e-12, "product {i},{c}");
                assert!((solved[i * stride + c] - col[i]).abs() < 1e-8 * (1.0 + col[i].abs()), "solve {i},{c}");
            }
        }
        assert!((0..n).all(|i| (width..stride).all(|c| solved[i * stride + c] == 0.0)), "untouched columns");
    }
}
