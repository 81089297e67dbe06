//! The convex planner against an independent convex solver (Clarabel, interior point).
//!
//! For the point robot without obstacles the problem is a convex QCQP (SPEC §3): quadratic
//! cost in `u` (positions are affine in `u`), an affine terminal equality and one
//! second-order cone `‖u_t‖ ≤ u_max` per step. Clarabel solves it as an SOCP; our ALM/PANOC
//! planner must reach the same optimal cost within 1e-6 relative.

#![allow(non_snake_case)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;
use slap::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
use slap::planner::{
    evaluate, solver_for, BodyBall, PlanRequest, PlannerSettings, SolverSettings, Start, Workspace,
};

struct Case {
    k: usize,
    dt: f64,
    u_max: f64,
    v: [f64; 2],
    lambda: f64,
    landmarks: Vec<[f64; 2]>,
    s0: [f64; 4],
    x0: [f64; 2],
    goal: [f64; 2],
}

fn dense_to_csc(m: &DMatrix<f64>, upper_only: bool) -> CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..cols {
        for r in 0..rows {
            if upper_only && r > c {
                continue;
            }
            let v = m[(r, c)];
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

/// Optimal cost by Clarabel: variables u (2K); x_t = x0 + dt Σ_{s<t} u_s.
fn clarabel_optimum(c: &Case) -> f64 {
    let n = 2 * c.k;
    let tr = c.s0[0] + c.s0[3];
    let nl = c.landmarks.len() as f64;
    let lsum = c
        .landmarks
        .iter()
        .fold([0.0, 0.0], |a, l| [a[0] + l[0], a[1] + l[1]]);
    let lsq: f64 = c.landmarks.iter().map(|l| l[0] * l[0] + l[1] * l[1]).sum();
    let mut P = DMatrix::zeros(n, n);
    let mut q = vec![0.0; n];
    let mut constant = 0.0;
    for t in 1..=c.k {
        // x_t = x0 + dt C_t u with C_t = [I I … I 0 …] (t blocks).
        let w = c.lambda * tr;
        for a in 0..t {
            for b in 0..t {
                for d in 0..2 {
                    P[(2 * a + d, 2 * b + d)] += 2.0 * w * nl * c.dt * c.dt;
                }
            }
            for d in 0..2 {
                q[2 * a + d] += w * (2.0 * nl * c.dt * c.x0[d] - 2.0 * c.dt * lsum[d]);
            }
        }
        constant += w
            * (nl * (c.x0[0] * c.x0[0] + c.x0[1] * c.x0[1])
                - 2.0 * (c.x0[0] * lsum[0] + c.x0[1] * lsum[1])
                + lsq);
    }
    for t in 0..c.k {
        for d in 0..2 {
            P[(2 * t + d, 2 * t + d)] += 2.0 * c.v[d];
        }
    }
    // Constraints: terminal equality (ZeroCone 2), then one SOC(3) per step.
    let m = 2 + 3 * c.k;
    let mut A = DMatrix::zeros(m, n);
    let mut b = vec![0.0; m];
    for t in 0..c.k {
        A[(0, 2 * t)] = c.dt;
        A[(1, 2 * t + 1)] = c.dt;
    }
    b[0] = c.goal[0] - c.x0[0];
    b[1] = c.goal[1] - c.x0[1];
    let mut cones = vec![SupportedConeT::ZeroConeT(2)];
    for t in 0..c.k {
        let r = 2 + 3 * t;
        b[r] = c.u_max;
        A[(r + 1, 2 * t)] = -1.0;
        A[(r + 2, 2 * t + 1)] = -1.0;
        cones.push(SupportedConeT::SecondOrderConeT(3));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(
        &dense_to_csc(&P, true),
        &q,
        &dense_to_csc(&A, false),
        &b,
        &cones,
        settings,
    )
    .unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "clarabel: {:?}",
        solver.solution.status
    );
    solver.solution.obj_val + constant
}

fn slap_optimum(c: &Case) -> (f64, f64, f64) {
    let model = Holonomic2d {
        process_noise: [0.0; 2],
        u_max: c.u_max,
    };
    let noise = NoiseGrowth {
        sigma0: 0.01,
        kappa: 0.0,
    };
    let sensor = RangeBearing {
        landmarks: c
            .landmarks
            .iter()
            .map(|l| Landmark { position: *l })
            .collect(),
        range: noise,
        bearing: noise,
        max_range: None,
        heading_index: None,
        aggregation: InfoAggregation::Sum,
    };
    let s0 = DMatrix::from_row_slice(2, 2, &c.s0);
    let balls = [BodyBall {
        offset: 0.0,
        radius: 0.0,
    }];
    let mut settings = PlannerSettings::new(2);
    settings.info_weight = c.lambda;
    settings.effort_weight = c.v.to_vec();
    // Straight-line start at constant speed.
    let mut u = Vec::with_capacity(2 * c.k);
    for _ in 0..c.k {
        u.push((c.goal[0] - c.x0[0]) / (c.k as f64 * c.dt));
        u.push((c.goal[1] - c.x0[1]) / (c.k as f64 * c.dt));
    }
    // S_t = S_0 along any nominal for the point robot.
    let p = PlanRequest {
        model: &model,
        sensor: &sensor,
        dt: c.dt,
        horizon: c.k,
        x_hat: &c.x0,
        s0: &s0,
        goal: &c.goal,
        balls: &balls,
        obstacles: &[],
        paths: &[],
    }
    .problem(&settings, None, &u)
    .unwrap();
    let mut start = Start::cold(u, 2);
    let rep = solver_for(&SolverSettings::default())
        .solve(&p, &mut start, None)
        .unwrap();
    let mut ws = Workspace::new(2, 2, c.k);
    (
        evaluate(&p, &start.controls, &mut ws, None).total,
        rep.terminal_residual,
        rep.max_saturation_violation,
    )
}

fn check(c: Case) {
    let reference = clarabel_optimum(&c);
    let (ours, residual, sat) = slap_optimum(&c);
    let rel = (ours - reference) / reference.abs();
    eprintln!("slap {ours:.12} clarabel {reference:.12} rel {rel:e}");
    assert!(
        rel.abs() < 1e-6,
        "slap {ours} vs clarabel {reference} (rel {rel:e})"
    );
    assert!(
        residual < 1e-8 && sat < 1e-8,
        "residual {residual}, saturation {sat}"
    );
}

#[test]
fn two_landmarks_like_the_convex_scenario() {
    check(Case {
        k: 40,
        dt: 0.1,
        u_max: 1.0,
        v: [2.0, 2.0],
        lambda: 1.0,
        landmarks: vec![[2.6, 0.2], [1.8, -0.8]],
        s0: [0.131, -0.074, -0.074, 0.0806],
        x0: [0.0, 0.0],
        goal: [2.0, 2.0],
    });
}

#[test]
fn saturation_active_with_three_landmarks_and_unequal_weights() {
    // The goal is 93% of the reach K·dt·u_max away, so many steps run at full speed.
    let reach = 30.0 * 0.1 * 1.0;
    let d = 0.93 * reach;
    check(Case {
        k: 30,
        dt: 0.1,
        u_max: 1.0,
        v: [0.5, 3.0],
        lambda: 4.0,
        landmarks: vec![[0.5, 2.0], [2.5, -1.0], [-1.0, 1.0]],
        s0: [0.3, 0.1, 0.1, 0.2],
        x0: [0.2, -0.1],
        goal: [0.2 + d / 2f64.sqrt(), -0.1 + d / 2f64.sqrt()],
    });
}

#[test]
fn strong_information_pull_far_landmark() {
    check(Case {
        k: 60,
        dt: 0.05,
        u_max: 2.0,
        v: [1.0, 1.0],
        lambda: 20.0,
        landmarks: vec![[3.0, -2.0]],
        s0: [0.05, 0.0, 0.0, 0.05],
        x0: [0.0, 0.0],
        goal: [-1.0, 2.0],
    });
}
