//! Every example of the CAREX collection (SLICOT BB01AD 1.1 to 4.4 with their default
//! parameters; Abels & Benner, SLICOT Working Note 1999-14; Benner, Laub & Mehrmann, TU
//! Chemnitz SPC 95_22) and sweeps of the parameters of the 2.x and 4.x families, against the
//! committed fixture `controller/tests/data/carex_fixtures.json` (scripts/gen_care_fixtures.py:
//! the problems from BB01AD's formulas and data files, scipy's `solve_continuous_are` as the
//! reference, BB01AD's exact X where it gives one). For every problem (issue 15, item 3):
//! - the error of K+ against the exact X where known, else its relative residual, is at most
//!   `max(1e-10, 10 x scipy's)` (the residual evaluated here with plain nalgebra);
//! - `A - G K+` is Hurwitz (nalgebra's eigenvalues, not the solver's Schur form);
//! - K-, where the solver returns it, has a residual within the same kind of bound and
//!   `A - G K-` is anti-Hurwitz; where it is absent, the report gives the reason;
//! - the solve is an error only where scipy has no stabilising solution either.
mod linalg_common;
use controller::linalg::{
    BalancedScratch, CareOptions, CareReport, CareWorkspace, LinalgError, Weight,
};
use linalg_common::{load_json, mat, rel_diff};
use nalgebra::{DMatrix, Dyn};
use serde_json::Value;

const FIXTURE: &str = "controller/tests/data/carex_fixtures.json";

/// Where the solver falls short of the target, with the diagnosis. The test requires each of
/// them still to fall short (so an improvement must shrink this list and the table in
/// docs/reference.md), and every other problem to pass.
/// None is left: CAREX 2.4 (K+ error 7.9e-10 against the bound 5.4e-10, the closed-loop
/// eigenvalue -1.4e-7 turning the residual's rounding into error) is solved by the compensated
/// Newton step `refine_stabilizing_precise` that `sms-sim care` runs.
const SHORTFALLS: &[(&str, &str)] = &[];
/// The floor of the bound: `max(FLOOR, 10 x scipy's)`.
const FLOOR: f64 = 1e-10;

/// A matrix stored as `{"rows", "cols", "ij": [[i, j, value], ...]}` (nonzeros only).
fn sparse(v: &Value) -> DMatrix<f64> {
    let dim = |k: &str| v[k].as_u64().unwrap_or_else(|| panic!("no {k} in {v}")) as usize;
    let mut m = DMatrix::zeros(dim("rows"), dim("cols"));
    for e in v["ij"].as_array().expect("ij") {
        let (i, j) = (
            e[0].as_u64().unwrap() as usize,
            e[1].as_u64().unwrap() as usize,
        );
        m[(i, j)] = e[2].as_f64().unwrap();
    }
    m
}

/// `G = B L^-T (B L^-T)'` with `R = L L'` (nalgebra's Cholesky), as the fixture's residual.
fn g_of(b: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let l = r.clone().cholesky().expect("R > 0").l();
    let lib = l
        .solve_lower_triangular(&b.transpose())
        .expect("L nonsingular");
    lib.transpose() * lib
}

/// `||A'X + XA - XGX + Q||_F / (2 ||XA||_F + ||XGX||_F + ||Q||_F)`.
fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let xgx = x * g * x;
    let res = a.transpose() * x + x * a - &xgx + q;
    res.norm() / (2.0 * (x * a).norm() + xgx.norm() + q.norm())
}

/// The extreme real parts (largest, smallest) of the spectrum of `m` by nalgebra's Schur form,
/// with a bounded number of QR sweeps (`complex_eigenvalues` iterates without bound and never
/// returned on a matrix it cannot deflate); `None` where it does not converge.
fn real_part_range(m: &DMatrix<f64>) -> Option<(f64, f64)> {
    let sweeps = 100 * m.nrows().max(1);
    // The transpose has the same spectrum and other rounding: CAREX 1.6's closed loop after
    // the compensated Newton step is one nalgebra's QR does not deflate, its transpose one it
    // does.
    let schur = m
        .clone()
        .try_schur(f64::EPSILON, sweeps)
        .or_else(|| m.transpose().try_schur(f64::EPSILON, sweeps))?;
    Some(
        schur
            .complex_eigenvalues()
            .iter()
            .fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), e| {
                (hi.max(e.re), lo.min(e.re))
            }),
    )
}

/// The 2-norm condition number of `r`.
fn cond(r: &DMatrix<f64>) -> f64 {
    let sv = r.clone().singular_values();
    sv.max() / sv.min()
}

fn opt(v: &Value) -> Option<f64> {
    v.as_f64()
}

/// One problem of the fixture with scipy's figures.
struct Case {
    name: String,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    exact: Option<DMatrix<f64>>,
    /// Why no stabilising solution exists (BB01AD's exact X is not stabilising), if so.
    none_exists: Option<String>,
    scipy: Value,
}

impl Case {
    fn of(v: &Value) -> Case {
        Case {
            name: v["name"].as_str().unwrap().to_string(),
            a: sparse(&v["A"]),
            b: sparse(&v["B"]),
            q: sparse(&v["Q"]),
            r: sparse(&v["R"]),
            exact: mat(&v["X_exact"]),
            none_exists: v["no_stabilizing_solution"].as_str().map(str::to_string),
            scipy: v["scipy"].clone(),
        }
    }
}

/// What the check of one problem found: a row of the table, and the violated properties.
struct Outcome {
    row: String,
    failures: Vec<String>,
}

/// As `sms-sim care`: the plain cold solve (the regulator's first step), and where it fails
/// the cold solve in balanced coordinates (`solve_cold_balanced`).
fn solve_as_sms_sim_care(
    ws: &mut CareWorkspace<Dyn, Dyn, Dyn>,
    case: &Case,
) -> Result<CareReport, LinalgError> {
    let opts = CareOptions::default();
    let (a, b, q, r) = (&case.a, &case.b, &case.q, &case.r);
    let mut scratch = BalancedScratch::new(Dyn(a.nrows()), Dyn(b.ncols()));
    let q = Weight::dense(q)?;
    let mut rep = ws.solve_cold(a, b, q, r, &opts).or_else(|e| {
        ws.solve_cold_balanced(a, b, q, r, &opts, &mut scratch)
            .map_err(|_| e)
    })?;
    if let Some(plus) = rep.stabilizing {
        rep.stabilizing = Some(ws.refine_stabilizing_precise(plus, a, q, &opts, &mut scratch)?);
    }
    Ok(rep)
}

/// Solve one problem cold as `sms-sim care` does and check it.
fn check(case: &Case) -> Outcome {
    let (n, m) = (case.a.nrows(), case.b.ncols());
    let mut ws = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n)).unwrap();
    let solved = solve_as_sms_sim_care(&mut ws, case);
    let scipy_has_kp = case.scipy["Kp_absent"].is_null();
    let mut failures = Vec::new();
    let name = &case.name;
    let rep = match (solved, &case.none_exists) {
        (Ok(_), Some(why)) => {
            failures.push(format!("{name}: a K+ returned where none exists: {why}"));
            let row = format!(
                "| {name} | {n} | {m} | returned | {} | - |",
                scipy_figure(case)
            );
            return Outcome { row, failures };
        }
        (Err(e), Some(_)) => {
            let row = format!(
                "| {name} | {n} | {m} | none exists; error: {e} | {} | - |",
                scipy_figure(case)
            );
            return Outcome { row, failures };
        }
        (Ok(rep), None) => rep,
        (Err(e), None) => {
            if scipy_has_kp {
                failures.push(format!("{name}: error where scipy solves: {e}"));
            }
            let row = format!(
                "| {name} | {n} | {m} | error: {e} | {} | - |",
                scipy_figure(case)
            );
            return Outcome { row, failures };
        }
    };
    let g = g_of(&case.b, &case.r);
    let kp = ws.stabilizing();
    let ours = check_plus(case, &g, kp, &rep, &mut failures);
    let minus = check_minus(case, &g, ws.antistabilizing(), &rep, &mut failures);
    let row = format!(
        "| {name} | {n} | {m} | {ours} | {} | {minus} |",
        scipy_figure(case)
    );
    Outcome { row, failures }
}

/// scipy's figure for the table: its error against the exact X, else its residual.
fn scipy_figure(case: &Case) -> String {
    let s = &case.scipy;
    match (opt(&s["error_Kp"]), opt(&s["residual_Kp"])) {
        (Some(e), _) if case.exact.is_some() => format!("err {e:.1e}"),
        (_, Some(r)) => format!("res {r:.1e}"),
        _ => "fails".to_string(),
    }
}

/// K+: error or residual within the bound, reported residual honest, `A - G K+` Hurwitz.
fn check_plus(
    case: &Case,
    g: &DMatrix<f64>,
    kp: &DMatrix<f64>,
    rep: &CareReport,
    failures: &mut Vec<String>,
) -> String {
    let name = &case.name;
    let s = &case.scipy;
    let res = residual(&case.a, g, &case.q, kp);
    let (figure, value, bound) = match &case.exact {
        Some(x) => {
            let err = rel_diff(kp, x);
            let bound = FLOOR.max(10.0 * opt(&s["error_Kp"]).unwrap_or(0.0));
            (format!("err {err:.1e}"), err, bound)
        }
        None => {
            let bound = FLOOR.max(10.0 * opt(&s["residual_Kp"]).unwrap_or(0.0));
            (format!("res {res:.1e}"), res, bound)
        }
    };
    if !(value <= bound) {
        failures.push(format!("{name}: K+ {figure} above the bound {bound:.1e}"));
    }
    let reported = rep.stabilizing.map_or(f64::NAN, |p| p.residual);
    // The solver's own residual (with K G, G = B L^-T, never G G') agrees with the one here up
    // to the rounding of evaluating either, about n eps cond(R) (CAREX 2.2's R is nearly
    // singular).
    let slack = case.a.nrows() as f64 * f64::EPSILON * cond(&case.r);
    if !((reported - res).abs() <= 0.1 * res + slack) {
        failures.push(format!(
            "{name}: reported K+ residual {reported:.2e} vs {res:.2e}"
        ));
    }
    match real_part_range(&(&case.a - g * kp)) {
        Some((hi, _)) if hi < 0.0 => {}
        Some((hi, _)) => failures.push(format!("{name}: A - G K+ has an eigenvalue at {hi:.2e}")),
        None => failures.push(format!(
            "{name}: nalgebra's Schur form of A - G K+ did not converge"
        )),
    }
    figure
}

/// K-: where returned, its residual within `max(1e-10, 10 x scipy's)` (1e-8, the solver's
/// `usable`, where scipy has none) and `A - G K-` anti-Hurwitz; where absent, a reason.
fn check_minus(
    case: &Case,
    g: &DMatrix<f64>,
    km: &DMatrix<f64>,
    rep: &CareReport,
    failures: &mut Vec<String>,
) -> String {
    let name = &case.name;
    let s = &case.scipy;
    match (&rep.antistabilizing, &rep.antistabilizing_error) {
        (Some(_), None) => {
            let res = residual(&case.a, g, &case.q, km);
            let bound = opt(&s["residual_Km"])
                .map_or(CareOptions::default().usable, |r| FLOOR.max(10.0 * r));
            if !(res <= bound) {
                failures.push(format!(
                    "{name}: K- residual {res:.1e} above the bound {bound:.1e}"
                ));
            }
            match real_part_range(&(&case.a - g * km)) {
                Some((_, lo)) if lo > 0.0 => {}
                Some((_, lo)) => {
                    failures.push(format!("{name}: A - G K- has an eigenvalue at {lo:.2e}"))
                }
                None => failures.push(format!(
                    "{name}: nalgebra's Schur form of A - G K- did not converge"
                )),
            }
            format!("res {res:.1e}")
        }
        (None, Some(e)) => {
            // Absent where scipy finds an accurate one would be a miss.
            if let Some(r) = opt(&s["residual_Km"]).filter(|&r| r <= FLOOR) {
                failures.push(format!(
                    "{name}: K- absent ({e}) where scipy's has residual {r:.1e}"
                ));
            }
            format!("absent: {}", reason(e))
        }
        other => {
            failures.push(format!("{name}: K- neither returned nor absent: {other:?}"));
            "?".to_string()
        }
    }
}

/// The reason of a missing K-, short.
fn reason(e: &LinalgError) -> String {
    match e {
        LinalgError::NoAntiStabilizingSolution { what } => what.to_string(),
        e => e.to_string(),
    }
}

/// Check the fixture's cases whose names `pick` selects; print their table; fail listing every
/// violated property. Returns how many cases were checked.
fn run(pick: impl Fn(&str) -> bool) -> usize {
    let fx = load_json(FIXTURE);
    let cases: Vec<Case> = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| pick(c["name"].as_str().unwrap()))
        .map(Case::of)
        .collect();
    let mut failures = Vec::new();
    println!("| problem | n | m | ours (K+) | scipy (K+) | K- (ours) |");
    println!("|---|---:|---:|---|---|---|");
    for case in &cases {
        let out = check(case);
        println!("{}", out.row);
        let shortfall = SHORTFALLS.iter().find(|(s, _)| *s == case.name);
        match (shortfall, out.failures.is_empty()) {
            (None, _) => failures.extend(out.failures),
            (Some((_, why)), false) => println!("  known shortfall: {why}"),
            (Some(_), true) => failures.push(format!(
                "{}: listed in SHORTFALLS but passes now: remove it",
                case.name
            )),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    cases.len()
}

/// A default example: a name without a parameter (`"2.4"`, `"2.9-kalman"`).
fn is_default(name: &str) -> bool {
    !name.contains(' ')
}

#[test]
fn carex_every_example_with_its_default_parameters() {
    let checked = run(|name| is_default(name) && name != "4.4");
    // 1.1-1.6, 2.1-2.9 (and 2.9's Kalman CARE), 3.1-3.2, 4.1-4.3.
    assert_eq!(checked, 21);
}

#[test]
fn carex_4_4_rotating_axle_n421() {
    assert_eq!(run(|name| name == "4.4"), 1);
}

#[test]
fn carex_sweeps_of_the_2x_family() {
    assert!(run(|name| !is_default(name) && name.starts_with('2')) >= 30);
}

#[test]
fn carex_sweeps_of_the_4x_family() {
    assert!(run(|name| !is_default(name) && name.starts_with('4')) >= 10);
}
