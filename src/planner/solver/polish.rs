//! The Gauss–Newton polish of the terminal equality that ends every solve.

use super::interior::InteriorSet;
use crate::planner::problem::{terminal_residual, terminal_vjp, Problem, Workspace};
use nalgebra::{DMatrix, DVector};

/// Gauss–Newton polish of the terminal equality: `Δu = −Jᵀ(J Jᵀ)⁻¹ F1` over the controls
/// that are not at their saturation bound, then projection. Accepted only while the residual
/// decreases (at most 4 steps); returns the final `‖F1‖`. Changes the cost by O(‖F1‖) only.
pub(crate) fn polish_terminal(p: &Problem, u: &mut [f64], ws: &mut Workspace) -> f64 {
    let n1 = p.goal.len();
    let n = p.n_decision();
    let nu = p.nu();
    let set = InteriorSet::new(p.model.saturation());
    let mut r = vec![0.0; n1];
    terminal_residual(p, u, ws, &mut r);
    let mut norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut jrow = vec![0.0; n];
    let mut d = vec![0.0; n1];
    for _ in 0..4 {
        if norm < 1e-13 {
            break;
        }
        // Free coordinates: strictly inside the saturation set.
        let free: Vec<bool> = (0..n)
            .map(|i| {
                let t = i / nu;
                set.is_free(&u[t * nu..(t + 1) * nu], i - t * nu)
            })
            .collect();
        let mut j = DMatrix::zeros(n1, n);
        for row in 0..n1 {
            d.iter_mut().for_each(|v| *v = 0.0);
            d[row] = 1.0;
            terminal_vjp(p, u, &d, ws, &mut jrow);
            for c in 0..n {
                if free[c] {
                    j[(row, c)] = jrow[c];
                }
            }
        }
        let jjt = &j * j.transpose();
        let Some(chol) = jjt.cholesky() else { break };
        let lam = chol.solve(&DVector::from_column_slice(&r));
        let du = j.transpose() * lam;
        let mut trial = u.to_vec();
        for (t, dv) in trial.iter_mut().zip(du.iter()) {
            *t -= dv;
        }
        p.project_controls(&mut trial);
        let mut rt = vec![0.0; n1];
        terminal_residual(p, &trial, ws, &mut rt);
        let nt = rt.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nt.is_nan() || nt >= norm {
            break;
        }
        u.copy_from_slice(&trial);
        r = rt;
        norm = nt;
    }
    norm
}
