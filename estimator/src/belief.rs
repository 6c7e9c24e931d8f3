//! The fitted mixture as the wire contract's `Belief`, with components kept in a stable order.

use shm_types::{Belief, BeliefFlags, GmmComponent, MAX_GMM_COMPONENTS, MessageKind, MsgHeader};

use crate::gmm::entropy::entropy_upper_bound;
use crate::gmm::{Component, Gmm};

/// What a belief message needs besides the mixture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeliefContext {
    /// The belief's own sequence number.
    pub seq: u64,
    /// Stamp of the state it incorporates.
    pub stamp_ns: u64,
    /// Sequence number of that state.
    pub source_state_seq: u64,
    /// Robot joints.
    pub dof: usize,
    /// Particles behind it.
    pub n_particles: usize,
    /// Effective sample size before resampling.
    pub effective_sample_size: f64,
    /// [`BeliefFlags`] bits.
    pub flags: u32,
}

/// The belief message of `gmm`, its components ordered to match `previous` (so that a
/// controller index keeps naming the same object mode from one step to the next).
pub fn to_belief(gmm: &Gmm, context: &BeliefContext, previous: Option<&Belief>) -> Belief {
    let mut belief = Belief::zeroed();
    belief.header = MsgHeader::new(MessageKind::Belief, context.seq, context.stamp_ns);
    belief.source_state_seq = context.source_state_seq;
    belief.n_joints = context.dof as u32;
    belief.n_particles = context.n_particles as u32;
    belief.effective_sample_size = context
        .effective_sample_size
        .min(context.n_particles as f64);
    belief.flags = context.flags & BeliefFlags::ALL;
    belief.entropy_upper_bound_nat = entropy_upper_bound(gmm);
    let order = stable_order(gmm, context.dof, previous);
    let heft_sum: f64 = gmm.components.iter().map(|c| c.heft).sum();
    for (slot, &index) in order.iter().enumerate().take(MAX_GMM_COMPONENTS) {
        belief.components[slot] = wire_component(&gmm.components[index], context.dof, heft_sum);
    }
    belief.n_components = order.len().min(MAX_GMM_COMPONENTS) as u32;
    belief
}

fn wire_component(c: &Component, dof: usize, heft_sum: f64) -> GmmComponent {
    let mut out = GmmComponent::zeroed();
    out.heft = c.heft / heft_sum;
    out.q_robot_rad[..dof].copy_from_slice(&c.mean_linear.as_slice()[..dof]);
    out.var_q_robot_rad2[..dof].copy_from_slice(&c.var_linear.as_slice()[..dof]);
    out.position_m
        .copy_from_slice(&c.mean_linear.as_slice()[dof..dof + 3]);
    out.var_position_m2
        .copy_from_slice(&c.var_linear.as_slice()[dof..dof + 3]);
    let q = c.mean_orientation.quaternion();
    // One sign for one rotation: w ≥ 0.
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    out.orientation_wxyz = [sign * q.w, sign * q.i, sign * q.j, sign * q.k];
    out.var_orientation_rad2
        .copy_from_slice(c.var_orientation.as_slice());
    out
}

/// Indices of `gmm`'s components in the order that best matches `previous`'s object positions
/// (greedy: the closest pair first); by descending heft when there is no previous belief.
fn stable_order(gmm: &Gmm, dof: usize, previous: Option<&Belief>) -> Vec<usize> {
    let k = gmm.components.len();
    let Some(previous) = previous.filter(|p| p.components().len() == k) else {
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|a, b| gmm.components[*b].heft.total_cmp(&gmm.components[*a].heft));
        return order;
    };
    let distance = |slot: usize, index: usize| {
        let p = &previous.components()[slot].position_m;
        let m = &gmm.components[index].mean_linear;
        (0..3).map(|d| (p[d] - m[dof + d]).powi(2)).sum::<f64>()
    };
    let mut pairs: Vec<(f64, usize, usize)> = (0..k)
        .flat_map(|slot| (0..k).map(move |index| (slot, index)))
        .map(|(slot, index)| (distance(slot, index), slot, index))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut order = vec![usize::MAX; k];
    let mut used = vec![false; k];
    for (_, slot, index) in pairs {
        if order[slot] == usize::MAX && !used[index] {
            order[slot] = index;
            used[index] = true;
        }
    }
    order
}
