//! Small symmetric positive definite solves by Cholesky (LDLᵀ), on plain fixed-size arrays.
//!
//! The pose solver's normal equations are 6×6 (LM step) and 8×8 (homography), solved once or a
//! few times per sample. nalgebra's general decompositions (LU with pivoting, `Cholesky` with
//! its generic storage) cost several times the arithmetic at these sizes; a Cholesky written out
//! for constant `N` is fully unrolled by the compiler and needs no pivoting, because the
//! matrices are Gram matrices.

/// Solves `A x = b` for a symmetric positive definite `A` of which only the upper triangle
/// (`a[i][j]`, `i ≤ j`) is read. `None` when a pivot falls to `1e-14` of its diagonal entry or
/// below (singular to working precision), or is not finite.
///
/// `A = Uᵀ D U` with `U` unit upper triangular (LDLᵀ): no square roots, whose latency sits on
/// the factorisation's serial chain six or eight times over. `A` is taken by value and
/// overwritten with `D U` (the rows before their division by the pivot) above the diagonal and
/// with `Uᵀ` below it, which is otherwise unread: no second matrix to zero per solve (that was
/// a `memset` call per LM step). Callers copy it anyway (LM damps a copy).
// Index loops spell out the textbook recurrences; constant bounds let them unroll.
#[allow(clippy::needless_range_loop)]
#[inline]
pub(crate) fn solve_upper<const N: usize>(mut a: [[f64; N]; N], b: &[f64; N]) -> Option<[f64; N]> {
    // After step i, row i of `a` holds D_ii · U_i· right of the diagonal and column i holds
    // U_i· below it (`a[j][i]` = U_ij); `inv[i]` = 1 / D_ii.
    let mut inv = [0.0f64; N];
    for i in 0..N {
        let diag = a[i][i];
        let mut d = diag;
        for k in 0..i {
            d -= a[i][k] * a[k][i];
        }
        // (One test: NaN fails both comparisons.)
        if !(d > 1e-14 * diag && d < f64::INFINITY) {
            return None;
        }
        a[i][i] = d;
        inv[i] = 1.0 / d;
        for j in i + 1..N {
            let mut s = a[i][j];
            for k in 0..i {
                s -= a[i][k] * a[k][j];
            }
            a[i][j] = s;
            a[j][i] = s * inv[i];
        }
    }
    // Uᵀ y = b, then D z = y, then U x = z, all in `x`.
    let mut x = *b;
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= a[i][k] * x[k];
        }
        x[i] = s;
    }
    for i in 0..N {
        x[i] *= inv[i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= a[k][i] * x[k];
        }
        x[i] = s;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SMatrix;

    #[test]
    fn matches_nalgebra_on_a_gram_matrix_and_rejects_singular_ones() {
        // A = Mᵀ M + I for a fixed M: well conditioned, symmetric positive definite.
        let m = SMatrix::<f64, 8, 8>::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0 - 0.4);
        let a = m.transpose() * m + SMatrix::<f64, 8, 8>::identity();
        let b = [1.0, -2.0, 0.5, 3.0, -1.5, 0.25, 2.0, -0.75];
        let mut arr = [[0.0; 8]; 8];
        for i in 0..8 {
            for j in 0..8 {
                // Garbage below the diagonal: it must not be read.
                arr[i][j] = if i <= j { a[(i, j)] } else { f64::NAN };
            }
        }
        let x = solve_upper(arr, &b).unwrap();
        let want = a
            .lu()
            .solve(&nalgebra::SVector::<f64, 8>::from_column_slice(&b))
            .unwrap();
        for i in 0..8 {
            assert!(
                (x[i] - want[i]).abs() < 1e-13 * (1.0 + want[i].abs()),
                "{x:?} vs {want}"
            );
        }
        // A rank-one matrix has no Cholesky factor.
        let v = [1.0, 2.0, 3.0];
        let r1: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| v[i] * v[j]));
        assert!(solve_upper(r1, &[1.0, 0.0, 0.0]).is_none());
        assert!(solve_upper([[f64::NAN]], &[1.0]).is_none());
        assert!(solve_upper([[-1.0]], &[1.0]).is_none());
    }
}
