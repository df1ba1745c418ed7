//! Mesh collision shapes, replaced before rapier loads the URDF. The
//! simulator collides with primitives only (no mesh format is built in), so
//! each `<mesh>` of a `<collision>` becomes a box:
//! - on a foot, the robot config's `[foot]` box (the sole; the model refuses a
//!   foot mesh without one);
//! - on any other link, the uniform box with the link's mass and principal
//!   moments of inertia, at its inertial frame (a link without mass loses the
//!   shape).
//!
//! Each replacement is returned as a sentence for a warning.

use capstep_model::robot::FootBox;
use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion};
use rapier3d_urdf::urdf_rs::{Collision, Geometry, Inertial, Pose, Robot, Vec3};

/// Replaces every mesh collision of `urdf`; `feet` names the two foot links.
/// The warnings, one per mesh.
pub fn replace_meshes(urdf: &mut Robot, feet: &[&str], foot: Option<&FootBox>) -> Vec<String> {
    let mut warnings = Vec::new();
    for link in &mut urdf.links {
        let is_foot = feet.contains(&link.name.as_str());
        let inertial = link.inertial.clone();
        let mut kept = Vec::with_capacity(link.collision.len());
        for c in link.collision.drain(..) {
            let Geometry::Mesh { filename, .. } = &c.geometry else {
                kept.push(c);
                continue;
            };
            let name = &link.name;
            let replaced = match (is_foot, foot) {
                (true, Some(f)) => Some(foot_box(&c, f)),
                (true, None) => None,
                (false, _) => inertia_box(&c, &inertial),
            };
            warnings.push(match &replaced {
                Some(b) => format!(
                    "link `{name}`: collision mesh `{filename}` is not simulated; replaced by \
                     a box of {:.3} x {:.3} x {:.3} m ({})",
                    b.1[0],
                    b.1[1],
                    b.1[2],
                    if is_foot {
                        "the robot config's [foot]"
                    } else {
                        "fitted to the link's inertia"
                    }
                ),
                None => format!(
                    "link `{name}`: collision mesh `{filename}` is not simulated and has no \
                     box to stand in (no mass, or a foot without [foot]): dropped"
                ),
            });
            if let Some((c, _)) = replaced {
                kept.push(c);
            }
        }
        link.collision = kept;
    }
    warnings
}

/// The config's foot box in place of collision `c`, and its size.
fn foot_box(c: &Collision, f: &FootBox) -> (Collision, [f64; 3]) {
    let collision = Collision {
        name: c.name.clone(),
        origin: Pose {
            xyz: Vec3(f.centre),
            rpy: Vec3([0.0; 3]),
        },
        geometry: Geometry::Box { size: Vec3(f.size) },
    };
    (collision, f.size)
}

/// The uniform solid box with the mass and principal moments of `inertial`,
/// along its principal axes, in place of collision `c`; `None` without mass
/// or with a non-finite inertia.
fn inertia_box(c: &Collision, inertial: &Inertial) -> Option<(Collision, [f64; 3])> {
    let m = inertial.mass.value;
    let i = &inertial.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    if !(m > 0.0 && tensor.iter().all(|v| v.is_finite())) {
        return None;
    }
    let eig = SymmetricEigen::new(tensor);
    let mut axes = eig.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let p = eig.eigenvalues;
    // A box a × b × c: I_1 = m (b² + c²) / 12, …, so a² = 6 (I_2 + I_3 − I_1) / m.
    let side = |k: usize| {
        let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
        (6.0 * (b + c - a) / m).max(1e-6).sqrt()
    };
    let size = [side(0), side(1), side(2)];
    let [r, pi, y] = *inertial.origin.rpy;
    let frame = Rotation3::from_euler_angles(r, pi, y) * Rotation3::from_matrix_unchecked(axes);
    let (roll, pitch, yaw) = UnitQuaternion::from_rotation_matrix(&frame).euler_angles();
    let collision = Collision {
        name: c.name.clone(),
        origin: Pose {
            xyz: inertial.origin.xyz,
            rpy: Vec3([roll, pitch, yaw]),
        },
        geometry: Geometry::Box { size: Vec3(size) },
    };
    Some((collision, size))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d_urdf::urdf_rs::{Inertia, Mass};

    fn inertial(m: f64, diag: [f64; 3], rpy: [f64; 3]) -> Inertial {
        Inertial {
            origin: Pose {
                xyz: Vec3([0.1, 0.0, -0.2]),
                rpy: Vec3(rpy),
            },
            mass: Mass { value: m },
            inertia: Inertia {
                ixx: diag[0],
                iyy: diag[1],
                izz: diag[2],
                ..Inertia::default()
            },
        }
    }

    fn mesh() -> Collision {
        Collision {
            name: None,
            origin: Pose::default(),
            geometry: Geometry::Mesh {
                filename: "package://robot/meshes/thigh.stl".into(),
                scale: None,
            },
        }
    }

    /// The inertia of a uniform box of mass `m` and size `s`.
    fn box_inertia(m: f64, s: [f64; 3]) -> [f64; 3] {
        let sq = s.map(|x| x * x);
        [
            m * (sq[1] + sq[2]) / 12.0,
            m * (sq[0] + sq[2]) / 12.0,
            m * (sq[0] + sq[1]) / 12.0,
        ]
    }

    #[test]
    fn the_fitted_box_has_the_links_mass_and_inertia() {
        let (m, s) = (2.0, [0.06, 0.08, 0.3]);
        let inert = inertial(m, box_inertia(m, s), [0.0; 3]);
        let (c, size) = inertia_box(&mesh(), &inert).unwrap();
        // The same box, along its principal axes (in some order).
        let Geometry::Box { size: got } = &c.geometry else {
            panic!("{c:?}")
        };
        assert_eq!(**got, size);
        let mut a = size;
        a.sort_by(f64::total_cmp);
        for (x, want) in a.iter().zip([0.06, 0.08, 0.3]) {
            assert!((x - want).abs() < 1e-12, "{size:?}");
        }
        // Its inertia about the link's frame equals the link's.
        let r = Rotation3::from_euler_angles(c.origin.rpy[0], c.origin.rpy[1], c.origin.rpy[2]);
        let d = box_inertia(m, size);
        let back = r.matrix() * Matrix3::from_diagonal(&d.into()) * r.matrix().transpose();
        let want = Matrix3::from_diagonal(&box_inertia(m, s).into());
        assert!((back - want).norm() < 1e-12, "{back} vs {want}");
        assert_eq!(*c.origin.xyz, [0.1, 0.0, -0.2]);
    }

    #[test]
    fn a_turned_inertial_frame_turns_the_box() {
        let (m, s) = (1.0, [0.05, 0.1, 0.2]);
        let rpy = [0.3, -0.2, 0.5];
        let inert = inertial(m, box_inertia(m, s), rpy);
        let (c, size) = inertia_box(&mesh(), &inert).unwrap();
        let r = Rotation3::from_euler_angles(c.origin.rpy[0], c.origin.rpy[1], c.origin.rpy[2]);
        let r0 = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        // In the link frame: the inertial frame's tensor, turned by its rpy.
        let back = r.matrix()
            * Matrix3::from_diagonal(&box_inertia(m, size).into())
            * r.matrix().transpose();
        let want = r0.matrix()
            * Matrix3::from_diagonal(&box_inertia(m, s).into())
            * r0.matrix().transpose();
        assert!((back - want).norm() < 1e-12);
    }

    #[test]
    fn feet_take_the_config_box_and_a_massless_link_loses_its_mesh() {
        let mut urdf = Robot {
            name: "r".into(),
            links: vec![],
            joints: vec![],
            materials: vec![],
        };
        for (name, m) in [("l_foot", 1.0), ("head", 0.0), ("thigh", 1.0)] {
            urdf.links.push(rapier3d_urdf::urdf_rs::Link {
                name: name.into(),
                inertial: inertial(m, box_inertia(m, [0.1, 0.1, 0.1]), [0.0; 3]),
                visual: vec![],
                collision: vec![mesh()],
            });
        }
        let f = FootBox {
            size: [0.2, 0.1, 0.03],
            centre: [0.02, 0.0, -0.035],
        };
        let w = replace_meshes(&mut urdf, &["l_foot", "r_foot"], Some(&f));
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].contains("l_foot") && w[0].contains("[foot]"), "{w:?}");
        assert!(w[1].contains("head") && w[1].contains("dropped"), "{w:?}");
        assert!(w[2].contains("thigh") && w[2].contains("inertia"), "{w:?}");
        let foot = &urdf.links[0].collision[0];
        assert!(matches!(&foot.geometry, Geometry::Box { size } if **size == f.size));
        assert_eq!(*foot.origin.xyz, f.centre);
        assert!(urdf.links[1].collision.is_empty());
        assert!(matches!(
            urdf.links[2].collision[0].geometry,
            Geometry::Box { .. }
        ));
    }
}
