"""Smooth forms of the objective terms, eqs (8), (9) and (12) (ref §5).

* eq (8): the 0/1 "equivalent collision" zeta has zero gradient almost
  everywhere; it becomes a hard separation constraint d >= R_safe plus the
  smooth surrogate zeta_s(d) = 1/2 [1 - tanh((d - R_safe)/w)];
* eq (9): |t_i - t_ic| becomes t_i - t_ic = s+ - s-, s+/- >= 0, cost s+ + s-
  (exact at the optimum for omega_4 > 0), built in `model.py`;
* eq (12): the weighted sum, divided by T_ref so that every term is O(1);
  T_ref = 1 s gives the paper's (unnormalised) value.

Not in the paper: a small control-smoothing term
w_s int sum_i [(alpha_dot/alpha_dot_max)^2 + (beta_dot/..)^2 + (mu_dot/..)^2] dt / T_ref
(``weights.control_smoothing``, default 0.1, `parameters.CONTROL_SMOOTHING`).  The paper's objective does not
depend on the rate controls except through the states, so they chatter at
their bounds; the term removes that at < 1 % of J.  It is reported separately
and is not part of `weighted_objective`.
"""

from .mathops import ops_for

EPS_DISTANCE = 1.0  # [m], keeps sqrt smooth at d = 0 (ref §5)


def collision_indicator(d_sq, safe_distance, width, ops=None):
    """Smooth equivalent collision zeta_s(d) in [0, 1] for squared distance d_sq, eq (8).

    SI units (m^2, m, m): the smoothing EPS_DISTANCE is 1 m.
    """
    ops = ops or ops_for(d_sq)
    d = ops.sqrt(d_sq + EPS_DISTANCE**2)
    return 0.5 * (1.0 - ops.tanh((d - safe_distance) / width))


def weighted_objective(weights, final_time, threat, collision, time_error, time_scale):
    """J of eq (12): [w1 (t_f - t_0) + w2 J_threat + w3 J_collision + w4 sum|t_i - t_ic|] / T_ref.

    ``weights`` has attributes time, threat, collision, cooperative_time.
    """
    return (
        weights.time * final_time
        + weights.threat * threat
        + weights.collision * collision
        + weights.cooperative_time * time_error
    ) / time_scale
