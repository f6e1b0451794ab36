//! The offline tools on a solution (feature `certify`): the SQP polish and
//! the optimality certificate, and their place in the summary.

use crate::certify::{
    certify, certify_nlp, certify_with_shifts, Certificate, CertifyOptions, Verdict,
};
use crate::nlp::{Nlp, Trajectory};
use crate::polish::{polish, PolishOptions, PolishReport};
use crate::solve::Solution;
use rdv_core::problem::Problem;

/// The certificate of `t` for `problem` as stated and, when that is
/// infeasible where the initial state forces it, the certificate against the
/// problem with those bounds moved: the polish's (`polished`, if it moved
/// any) or else `t`'s own violations ([`Nlp::forced_relaxation`]).
pub fn certify_trajectory(
    problem: &Problem,
    t: &Trajectory,
    polished: Option<&PolishReport>,
    options: &CertifyOptions,
) -> (Certificate, Option<Certificate>) {
    let cert = certify(problem, t, options);
    let relaxed = match polished.and_then(|p| p.shifts.as_deref()) {
        Some(s) => Some(certify_with_shifts(problem, t, s, options)),
        None if cert.verdict == Verdict::Infeasible => Nlp::new(problem)
            .forced_relaxation(t, options.feasibility_tolerance)
            .map(|nlp| certify_nlp(&nlp, t, options)),
        None => None,
    };
    (cert, relaxed)
}

impl Solution {
    /// Polishes the trajectory by SQP on the hard-constrained problem and
    /// replaces it with the result (the solver outcome stays PRONTO's).
    pub fn polish(&mut self, options: &PolishOptions) {
        let (t, report) = polish(&self.problem, &self.trajectory(), options);
        let (x, u) = t.to_arrays();
        self.x = x;
        self.u = u;
        self.assess();
        self.polish = Some(report);
        self.certificate = None;
        self.certificate_relaxed = None;
    }

    /// Certifies the trajectory held and keeps the certificate; when the
    /// stated problem is infeasible where the initial state forces it, also
    /// certifies it against the problem with those bounds moved (the polish's
    /// if it moved them, else the trajectory's own violations).
    pub fn certify(&mut self, options: &CertifyOptions) -> &Certificate {
        let (cert, relaxed) = certify_trajectory(
            &self.problem,
            &self.trajectory(),
            self.polish.as_ref(),
            options,
        );
        self.certificate_relaxed = relaxed;
        self.certificate.insert(cert)
    }
}
