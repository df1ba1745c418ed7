//! The URDF's kinematic tree: the root link, and the two legs found by their
//! axis sequence (hip yaw z, roll x, pitch y, knee y, ankle pitch y, roll x)
//! whatever the joints and links are called, or named by a robot config.

use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::EPS;

/// Axes of a leg's six joints, hip to ankle, in each joint's frame (all
/// parallel to the trunk's at q = 0).
pub const AXES: [[f64; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
];

/// The joints and links of a URDF by name.
pub struct Tree<'u> {
    pub joints: BTreeMap<&'u str, &'u urdf_rs::Joint>,
    pub links: BTreeMap<&'u str, &'u urdf_rs::Link>,
    /// The root link: the child of no joint.
    pub root: &'u str,
}

pub fn movable(j: &urdf_rs::Joint) -> bool {
    matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
    )
}

impl<'u> Tree<'u> {
    pub fn new(urdf: &'u urdf_rs::Robot) -> Result<Self, String> {
        let mut links = BTreeMap::new();
        for l in &urdf.links {
            if links.insert(l.name.as_str(), l).is_some() {
                return Err(format!("link `{}` is defined twice", l.name));
            }
        }
        let mut joints = BTreeMap::new();
        let mut parent_joint = BTreeMap::new();
        for j in &urdf.joints {
            if joints.insert(j.name.as_str(), j).is_some() {
                return Err(format!("joint `{}` is defined twice", j.name));
            }
            for l in [&j.parent.link, &j.child.link] {
                if !links.contains_key(l.as_str()) {
                    return Err(format!("joint `{}` names a missing link `{l}`", j.name));
                }
            }
            if let Some(other) = parent_joint.insert(j.child.link.as_str(), j) {
                return Err(format!(
                    "link `{}` is the child of two joints, `{}` and `{}`",
                    j.child.link, other.name, j.name
                ));
            }
            use urdf_rs::JointType::*;
            if !matches!(j.joint_type, Revolute | Continuous | Fixed) {
                return Err(format!(
                    "joint `{}` is {:?}: capstep takes revolute, continuous and fixed joints",
                    j.name, j.joint_type
                ));
            }
        }
        let roots: Vec<&str> = links
            .keys()
            .copied()
            .filter(|l| !parent_joint.contains_key(l))
            .collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err("the joints form a loop: no link is the root".into()),
            many => {
                return Err(format!(
                    "links {many:?} are each the child of no joint: the tree needs one root (the trunk)"
                ))
            }
        };
        Ok(Self {
            joints,
            links,
            root,
        })
    }

    /// The joints whose parent is `link`.
    pub fn children<'a>(&'a self, link: &'a str) -> impl Iterator<Item = &'u urdf_rs::Joint> + 'a {
        self.joints
            .values()
            .copied()
            .filter(move |j| j.parent.link == link)
    }

    /// The two legs' joint names, hip yaw to ankle roll: each a chain of six
    /// movable joints from the root whose axes are [`AXES`].
    pub fn find_legs(&self) -> Result<Vec<[&'u str; 6]>, String> {
        let mut legs = Vec::new();
        for start in self.children(self.root).filter(|j| movable(j)) {
            let mut chain = vec![start];
            while chain.len() < 6 {
                let last = chain[chain.len() - 1];
                let next: Vec<_> = self
                    .children(&last.child.link)
                    .filter(|j| movable(j))
                    .collect();
                match next.as_slice() {
                    [j] => chain.push(j),
                    [] => break,
                    many => {
                        let names: Vec<_> = many.iter().map(|j| j.name.as_str()).collect();
                        return Err(format!(
                            "link `{}` carries {} movable joints {names:?}: a leg is one chain",
                            last.child.link,
                            many.len()
                        ));
                    }
                }
            }
            let names: Vec<&str> = chain.iter().map(|j| j.name.as_str()).collect();
            if chain.len() < 6 {
                return Err(format!(
                    "the chain from joint `{}` ({names:?}) has {} movable joints: a leg needs 6 \
                     (hip yaw, roll, pitch, knee, ankle pitch, roll); make other limbs' joints fixed",
                    start.name,
                    chain.len()
                ));
            }
            for (i, j) in chain.iter().enumerate() {
                let axis = Vector3::from(j.axis.xyz.0);
                if (axis - Vector3::from(AXES[i])).norm() > EPS {
                    return Err(format!(
                        "joint `{}`, joint {} of the chain from `{}`: axis must be {:?} \
                         (hip yaw z, roll x, pitch y, knee y, ankle pitch y, roll x), found {:?}",
                        j.name,
                        i + 1,
                        start.name,
                        AXES[i],
                        j.axis.xyz.0
                    ));
                }
            }
            legs.push(std::array::from_fn(|i| names[i]));
        }
        if legs.len() != 2 {
            let found: Vec<&str> = legs.iter().map(|l: &[&str; 6]| l[0]).collect();
            let outside: Vec<&str> = self
                .joints
                .values()
                .filter(|j| movable(j) && !legs.iter().flatten().any(|n| *n == j.name))
                .map(|j| j.name.as_str())
                .collect();
            return Err(format!(
                "found {} leg chains from the root link `{}` (starting at {found:?}): need two; \
                 moving joints in no leg: {outside:?}",
                legs.len(),
                self.root
            ));
        }
        Ok(legs)
    }

    /// A named leg (robot config `[legs]`): six joints, each the child of the
    /// one before, the first on the root.
    pub fn named_leg(&self, names: &[String; 6]) -> Result<[&'u str; 6], String> {
        let mut parent = self.root.to_owned();
        let mut out = [""; 6];
        for (i, n) in names.iter().enumerate() {
            let j = self
                .joints
                .get(n.as_str())
                .ok_or_else(|| format!("robot config [legs]: no joint `{n}` in the URDF"))?;
            if j.parent.link != parent {
                return Err(format!(
                    "robot config [legs]: joint `{n}` must have `{parent}` as parent, found `{}`",
                    j.parent.link
                ));
            }
            if !movable(j) {
                return Err(format!("joint `{n}` must be revolute or continuous"));
            }
            out[i] = j.name.as_str();
            parent = j.child.link.clone();
        }
        Ok(out)
    }

    /// The links below `link` through fixed joints only (its rigid
    /// attachments), with each one's pose in `link`'s frame.
    pub fn fixed_descendants(
        &self,
        link: &str,
    ) -> Result<Vec<(&'u urdf_rs::Link, nalgebra::Isometry3<f64>)>, String> {
        let mut out = Vec::new();
        let mut stack = vec![(link.to_owned(), nalgebra::Isometry3::identity())];
        while let Some((l, pose)) = stack.pop() {
            for j in self.children(&l) {
                if j.joint_type != urdf_rs::JointType::Fixed {
                    continue;
                }
                let p = pose * super::pose(&j.origin, &format!("joint `{}`", j.name))?;
                out.push((self.links[j.child.link.as_str()], p));
                stack.push((j.child.link.clone(), p));
            }
        }
        Ok(out)
    }
}
