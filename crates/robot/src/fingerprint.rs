//! The robot's identity for files baked for it: a hash of every parameter of the model.

use crate::Planar3;

impl Planar3 {
    /// BLAKE3 over the name and the bit patterns of every parameter, so that a library
    /// baked for other parameters is refused, and two robots that differ in any number
    /// differ here.
    ///
    /// The destructuring names every field: a new parameter does not compile until it is
    /// hashed (or said here why not). The byte layout is that of format version 2's
    /// fingerprint (tag `planar3-v1`), so stored libraries keep matching.
    pub fn fingerprint(&self) -> [u8; 32] {
        let Planar3 {
            name,
            length,
            mass,
            com,
            inertia,
            viscous,
            coulomb,
            friction_smoothing,
            armature,
            tau_max,
            gravity,
            q2_min,
            q2_max,
        } = self;
        let mut h = blake3::Hasher::new();
        h.update(b"planar3-v1");
        h.update(name.as_bytes());
        for group in [length, mass, com, inertia, viscous, coulomb, armature, tau_max] {
            for v in group {
                h.update(&v.to_le_bytes());
            }
        }
        for v in [friction_smoothing, gravity, q2_min, q2_max] {
            h.update(&v.to_le_bytes());
        }
        *h.finalize().as_bytes()
    }
}

impl crate::chain::Model {
    /// BLAKE3 over the name and the bit patterns of every constant of the chain (per joint
    /// its kind, axis, placement, inertia, limits and motor data; gravity; the tip), so that
    /// a library baked for one chain is refused for any other. The destructuring names every
    /// field: a new constant does not compile until it is hashed.
    pub fn fingerprint(&self) -> [u8; 32] {
        let crate::chain::Model {
            name,
            joints,
            gravity,
            tip_parent,
            x_tip,
            base_link,
            tip_link,
        } = self;
        let mut h = blake3::Hasher::new();
        h.update(b"chain-v1");
        for s in [name, base_link, tip_link] {
            h.update(&(s.len() as u64).to_le_bytes());
            h.update(s.as_bytes());
        }
        let mut f = |v: f64| {
            h.update(&v.to_le_bytes());
        };
        gravity.iter().for_each(|v| f(*v));
        x_tip.e.iter().flatten().chain(&x_tip.r).for_each(|v| f(*v));
        f(tip_parent.map_or(-1.0, |p| p as f64));
        for j in joints {
            let crate::chain::Joint {
                name,
                kind,
                axis,
                parent,
                x_tree,
                inertia,
                s,
                q_min,
                q_max,
                v_max,
                tau_max,
                armature,
                viscous,
                coulomb,
                friction_smoothing,
            } = j;
            f(name.len() as f64);
            name.bytes().for_each(|b| f(b as f64));
            f(*kind as u8 as f64);
            f(parent.map_or(-1.0, |p| p as f64));
            axis.iter()
                .chain(x_tree.e.iter().flatten())
                .chain(&x_tree.r)
                .chain(std::iter::once(&inertia.m))
                .chain(&inertia.h)
                .chain(inertia.i.iter().flatten())
                .chain(&s.ang)
                .chain(&s.lin)
                .chain([
                    q_min,
                    q_max,
                    v_max,
                    tau_max,
                    armature,
                    viscous,
                    coulomb,
                    friction_smoothing,
                ])
                .for_each(|v| f(*v));
        }
        *h.finalize().as_bytes()
    }
}

impl crate::chain::Chain {
    /// The chain's [`Model::fingerprint`](crate::chain::Model::fingerprint) with the
    /// tracking gains: what a joint-space library records of the robot it was baked for.
    pub fn fingerprint(&self) -> [u8; 32] {
        let mut h = blake3::Hasher::new();
        h.update(b"robot-file-v1");
        h.update(&self.model.fingerprint());
        for v in self.gains.kp.iter().chain(&self.gains.kv) {
            h.update(&v.to_le_bytes());
        }
        *h.finalize().as_bytes()
    }
}

#[cfg(test)]
mod tests {
    use crate::{Planar3, RobotSpec};

    fn arm() -> Planar3 {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/planar3.toml");
        Planar3::from_spec(&RobotSpec::from_file(path.as_ref()).expect("the shipped robot file"))
    }

    #[test]
    fn every_parameter_changes_the_fingerprint() {
        let base = arm();
        let f0 = base.fingerprint();
        assert_eq!(f0, base.clone().fingerprint(), "deterministic");
        let edits: Vec<fn(&mut Planar3)> = vec![
            |a| a.name.push('x'),
            |a| a.length[0] += 1e-12,
            |a| a.mass[1] += 1e-12,
            |a| a.com[2] += 1e-12,
            |a| a.inertia[0] += 1e-12,
            |a| a.viscous[1] += 1e-12,
            |a| a.coulomb[2] += 1e-12,
            |a| a.friction_smoothing += 1e-12,
            |a| a.armature[0] += 1e-12,
            |a| a.tau_max[1] += 1e-12,
            |a| a.gravity += 1e-12,
            |a| a.q2_min += 1e-12,
            |a| a.q2_max += 1e-12,
        ];
        for (i, edit) in edits.iter().enumerate() {
            let mut a = base.clone();
            edit(&mut a);
            assert_ne!(a.fingerprint(), f0, "edit {i} left the fingerprint unchanged");
        }
    }
}
