//! Returns and advantages of a rollout, as the reference's A3C computes them
//! (`runners/train_util.py`): discounted returns bootstrapped from the last value, and
//! generalised advantage estimation (GAE) with `τ = 1` by default.

/// Discounted returns `R_t` and GAE advantages `A_t` of one environment's rollout.
///
/// `values` has one entry per step (`V(s_t)`); `bootstrap` is `V(s_T)` when the rollout was cut
/// before the episode ended and 0 when it ended (Done or the step cap, which the reference
/// also treats as terminal).
///
/// ```
/// use trainer::rollout::returns_and_advantages;
/// let (r, a) = returns_and_advantages(&[-0.01, 5.0], &[0.5, 1.0], 0.0, 0.99, 1.0);
/// assert!((r[1] - 5.0).abs() < 1e-6 && (r[0] - (-0.01 + 0.99 * 5.0)).abs() < 1e-6);
/// assert!((a[1] - 4.0).abs() < 1e-6);
/// ```
///
/// # Panics
/// When `rewards` and `values` differ in length.
pub fn returns_and_advantages(
    rewards: &[f32],
    values: &[f32],
    bootstrap: f32,
    gamma: f32,
    tau: f32,
) -> (Vec<f32>, Vec<f32>) {
    assert_eq!(rewards.len(), values.len(), "one value per reward");
    let dones = vec![false; rewards.len()];
    batched_returns_and_advantages(rewards, &dones, values, &[bootstrap], 1, gamma, tau)
}

/// [`returns_and_advantages`] of a `T × B` rollout of `b` lockstep environments, stored
/// t-major (entry `t·b + i` is environment `i` at step `t`), whose episodes may end inside it:
/// `dones[k]` marks a step that ended its episode, so nothing flows back across it (the
/// return and the advantage restart from 0 there). `bootstrap[i]` is `V(s_T)` of environment
/// `i`, 0 when its last step ended an episode.
///
/// # Panics
/// When the slices do not hold `T · b` steps and `b` bootstrap values.
pub fn batched_returns_and_advantages(
    rewards: &[f32],
    dones: &[bool],
    values: &[f32],
    bootstrap: &[f32],
    b: usize,
    gamma: f32,
    tau: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    assert!(
        b > 0
            && n.is_multiple_of(b)
            && dones.len() == n
            && values.len() == n
            && bootstrap.len() == b,
        "a T x B rollout: {n} rewards, {} dones, {} values, {} bootstrap values, B = {b}",
        dones.len(),
        values.len(),
        bootstrap.len()
    );
    let t_len = n / b;
    let mut returns = vec![0.0; n];
    let mut advantages = vec![0.0; n];
    for (i, boot) in bootstrap.iter().enumerate() {
        let mut r = *boot;
        let mut next_value = *boot;
        let mut gae = 0.0f32;
        for t in (0..t_len).rev() {
            let k = t * b + i;
            if dones[k] {
                r = 0.0;
                next_value = 0.0;
                gae = 0.0;
            }
            r = gamma * r + rewards[k];
            returns[k] = r;
            let delta = rewards[k] + gamma * next_value - values[k];
            gae = gae * gamma * tau + delta;
            advantages[k] = gae;
            next_value = values[k];
        }
    }
    (returns, advantages)
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;

    #[test]
    fn three_step_rollout_by_hand() {
        // r = [-0.01, 0.1, 5], V = [0.2, 0.4, 1.0], episode ended (bootstrap 0), γ = 0.9.
        let (r, a) = returns_and_advantages(&[-0.01, 0.1, 5.0], &[0.2, 0.4, 1.0], 0.0, 0.9, 1.0);
        assert_relative_eq!(r[2], 5.0);
        assert_relative_eq!(r[1], 0.1 + 0.9 * 5.0);
        assert_relative_eq!(r[0], -0.01 + 0.9 * (0.1 + 0.9 * 5.0), epsilon = 1e-6);
        // τ = 1: the advantage is the return minus the value.
        for t in 0..3 {
            assert_relative_eq!(a[t], r[t] - [0.2, 0.4, 1.0][t], epsilon = 1e-6);
        }
    }

    #[test]
    fn bootstrap_and_tau() {
        let (r, _) = returns_and_advantages(&[0.0], &[0.0], 2.0, 0.5, 1.0);
        assert_relative_eq!(r[0], 1.0);
        // τ = 0: one-step TD errors.
        let (_, a) = returns_and_advantages(&[1.0, 1.0], &[0.5, 0.25], 0.0, 1.0, 0.0);
        assert_relative_eq!(a[1], 1.0 - 0.25);
        assert_relative_eq!(a[0], 1.0 + 0.25 - 0.5);
    }
}
