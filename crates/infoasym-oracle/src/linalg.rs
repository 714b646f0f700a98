//! Dense linear solves for small tabular problems (policy evaluation, occupancy).

use crate::OracleError;

/// Solves `A x = b` for square row-major `a` (n × n) by Gaussian elimination with partial pivoting.
pub fn solve(mut a: Vec<f64>, mut b: Vec<f64>, context: &'static str) -> Result<Vec<f64>, OracleError> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))
            .ok_or(OracleError::Singular(context))?;
        if a[pivot * n + col].abs() < 1e-300 {
            return Err(OracleError::Singular(context));
        }
        if pivot != col {
            for k in 0..n {
                a.swap(col * n + k, pivot * n + k);
            }
            b.swap(col, pivot);
        }
        let inv = 1.0 / a[col * n + col];
        for row in col + 1..n {
            let f = a[row * n + col] * inv;
            if f != 0.0 {
                for k in col..n {
                    a[row * n + k] -= f * a[col * n + k];
                }
                b[row] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| a[row * n + k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row * n + row];
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn solves_a_small_system() {
        let x = super::solve(vec![2.0, 1.0, 1.0, 3.0], vec![3.0, 5.0], "test").unwrap();
        assert!((x[0] - 0.8).abs() < 1e-12 && (x[1] - 1.4).abs() < 1e-12);
        assert!(super::solve(vec![1.0, 2.0, 2.0, 4.0], vec![1.0, 2.0], "test").is_err());
    }
}
