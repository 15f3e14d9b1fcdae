//! Featherstone's spatial algebra (RBDA = R. Featherstone, *Rigid Body Dynamics Algorithms*,
//! 2008, chapter 2 and Table 2.8), on small arrays generic over [`Scalar`].
//!
//! Motion vectors are (angular w, linear v), force vectors (moment n, force f), both in the
//! coordinates of one frame and about its origin. A [`Transform`] `X = (E, r)` maps frame A to
//! frame B: `E` rotates A-coordinates into B-coordinates and `r` is B's origin in A-coordinates,
//! so `X m = (E w, E (v - r x w))` (RBDA (2.24)). nalgebra is not used here because its
//! matrices need its own scalar traits, which [`crate::Interval`] does not implement.

use crate::Scalar;

/// A 3-vector.
pub type V3<T> = [T; 3];
/// A 3x3 matrix, row-major.
pub type M3<T> = [[T; 3]; 3];

/// `a + b`.
#[inline]
pub fn add<T: Scalar + Copy>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
#[inline]
pub fn sub<T: Scalar + Copy>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a s`.
#[inline]
pub fn scale<T: Scalar + Copy>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
#[inline]
pub fn dot<T: Scalar + Copy>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a x b`.
#[inline]
pub fn cross<T: Scalar + Copy>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `E v`.
#[inline]
pub fn mul_mv<T: Scalar + Copy>(e: &M3<T>, v: &V3<T>) -> V3<T> {
    [
        e[0][0] * v[0] + e[0][1] * v[1] + e[0][2] * v[2],
        e[1][0] * v[0] + e[1][1] * v[1] + e[1][2] * v[2],
        e[2][0] * v[0] + e[2][1] * v[1] + e[2][2] * v[2],
    ]
}

/// `E^T v`.
#[inline]
pub fn mul_mtv<T: Scalar + Copy>(e: &M3<T>, v: &V3<T>) -> V3<T> {
    [
        e[0][0] * v[0] + e[1][0] * v[1] + e[2][0] * v[2],
        e[0][1] * v[0] + e[1][1] * v[1] + e[2][1] * v[2],
        e[0][2] * v[0] + e[1][2] * v[1] + e[2][2] * v[2],
    ]
}

/// `A B`.
#[inline]
pub fn mul_mm<T: Scalar + Copy>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// `A^T`.
#[inline]
pub fn transpose<T: Scalar + Copy>(a: &M3<T>) -> M3<T> {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

/// Lifts a constant vector into `T`.
#[inline]
pub fn cst3<T: Scalar>(v: &V3<f64>) -> V3<T> {
    [T::cst(v[0]), T::cst(v[1]), T::cst(v[2])]
}

/// Lifts a constant matrix into `T`.
#[inline]
pub fn cst33<T: Scalar>(a: &M3<f64>) -> M3<T> {
    std::array::from_fn(|i| cst3(&a[i]))
}

/// The zero vector.
#[inline]
pub fn zero3<T: Scalar>() -> V3<T> {
    [T::cst(0.0), T::cst(0.0), T::cst(0.0)]
}

/// A spatial motion vector (velocity, acceleration, a joint's motion subspace): RBDA §2.2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<T> {
    /// Angular part w.
    pub ang: V3<T>,
    /// Linear part v (of the body-fixed point at the frame's origin).
    pub lin: V3<T>,
}

/// A spatial force vector (moment about the frame's origin, force): RBDA §2.3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Force<T> {
    /// Moment n about the origin.
    pub ang: V3<T>,
    /// Force f.
    pub lin: V3<T>,
}

impl<T: Scalar + Copy> Motion<T> {
    /// The zero motion.
    pub fn zero() -> Self {
        Motion {
            ang: zero3(),
            lin: zero3(),
        }
    }
    /// A constant motion lifted into `T`.
    pub fn cst(m: &Motion<f64>) -> Self {
        Motion {
            ang: cst3(&m.ang),
            lin: cst3(&m.lin),
        }
    }
    /// `self + o`.
    pub fn add(&self, o: &Self) -> Self {
        Motion {
            ang: add(&self.ang, &o.ang),
            lin: add(&self.lin, &o.lin),
        }
    }
    /// `self s`.
    pub fn scale(&self, s: T) -> Self {
        Motion {
            ang: scale(&self.ang, s),
            lin: scale(&self.lin, s),
        }
    }
    /// Motion cross product `self x m` (RBDA (2.31)).
    pub fn cross_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion {
            ang: cross(&self.ang, &m.ang),
            lin: add(&cross(&self.ang, &m.lin), &cross(&self.lin, &m.ang)),
        }
    }
    /// Force cross product `self x* f` (RBDA (2.32)).
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        Force {
            ang: add(&cross(&self.ang, &f.ang), &cross(&self.lin, &f.lin)),
            lin: cross(&self.ang, &f.lin),
        }
    }
    /// The scalar product with a force, `self . f` (power).
    pub fn dot_force(&self, f: &Force<T>) -> T {
        dot(&self.ang, &f.ang) + dot(&self.lin, &f.lin)
    }
    /// As a 6-array (angular first).
    pub fn to_array(&self) -> [T; 6] {
        [
            self.ang[0],
            self.ang[1],
            self.ang[2],
            self.lin[0],
            self.lin[1],
            self.lin[2],
        ]
    }
}

impl<T: Scalar + Copy> Force<T> {
    /// The zero force.
    pub fn zero() -> Self {
        Force {
            ang: zero3(),
            lin: zero3(),
        }
    }
    /// `self + o`.
    pub fn add(&self, o: &Self) -> Self {
        Force {
            ang: add(&self.ang, &o.ang),
            lin: add(&self.lin, &o.lin),
        }
    }
    /// `self - o`.
    pub fn sub(&self, o: &Self) -> Self {
        Force {
            ang: sub(&self.ang, &o.ang),
            lin: sub(&self.lin, &o.lin),
        }
    }
    /// `self s`.
    pub fn scale(&self, s: T) -> Self {
        Force {
            ang: scale(&self.ang, s),
            lin: scale(&self.lin, s),
        }
    }
    /// From a 6-array (moment first).
    pub fn from_array(a: &[T; 6]) -> Self {
        Force {
            ang: [a[0], a[1], a[2]],
            lin: [a[3], a[4], a[5]],
        }
    }
    /// As a 6-array (moment first).
    pub fn to_array(&self) -> [T; 6] {
        [
            self.ang[0],
            self.ang[1],
            self.ang[2],
            self.lin[0],
            self.lin[1],
            self.lin[2],
        ]
    }
}

/// A Plücker coordinate transform `X = (E, r)` from frame A to frame B (RBDA §2.8, Table 2.8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<T> {
    /// Rotation taking A-coordinates to B-coordinates.
    pub e: M3<T>,
    /// B's origin in A-coordinates.
    pub r: V3<T>,
}

impl<T: Scalar + Copy> Transform<T> {
    /// The identity.
    pub fn identity() -> Self {
        let (o, z) = (T::cst(1.0), T::cst(0.0));
        Transform {
            e: [[o, z, z], [z, o, z], [z, z, o]],
            r: zero3(),
        }
    }
    /// A constant transform lifted into `T`.
    pub fn cst(x: &Transform<f64>) -> Self {
        Transform {
            e: cst33(&x.e),
            r: cst3(&x.r),
        }
    }
    /// `X m = (E w, E (v - r x w))`.
    pub fn apply_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion {
            ang: mul_mv(&self.e, &m.ang),
            lin: mul_mv(&self.e, &sub(&m.lin, &cross(&self.r, &m.ang))),
        }
    }
    /// `X^-1 m = (E^T w, E^T v + r x E^T w)`: B-coordinates back to A.
    pub fn inv_apply_motion(&self, m: &Motion<T>) -> Motion<T> {
        let ang = mul_mtv(&self.e, &m.ang);
        Motion {
            lin: add(&mul_mtv(&self.e, &m.lin), &cross(&self.r, &ang)),
            ang,
        }
    }
    /// `X* f = (E (n - r x f), E f)`: a force from A-coordinates to B.
    pub fn apply_force(&self, f: &Force<T>) -> Force<T> {
        Force {
            ang: mul_mv(&self.e, &sub(&f.ang, &cross(&self.r, &f.lin))),
            lin: mul_mv(&self.e, &f.lin),
        }
    }
    /// `X^T f = (E^T n + r x E^T f, E^T f)`: a force from B-coordinates back to A.
    pub fn inv_apply_force(&self, f: &Force<T>) -> Force<T> {
        let lin = mul_mtv(&self.e, &f.lin);
        Force {
            ang: add(&mul_mtv(&self.e, &f.ang), &cross(&self.r, &lin)),
            lin,
        }
    }
    /// `self o` (first `o`, then `self`): `(E1 E2, r2 + E2^T r1)`.
    pub fn compose(&self, o: &Transform<T>) -> Transform<T> {
        Transform {
            e: mul_mm(&self.e, &o.e),
            r: add(&o.r, &mul_mtv(&o.e, &self.r)),
        }
    }
    /// A rotation about the unit `axis` by `q` as a transform (the joint transform of a
    /// revolute joint, RBDA Table 4.1 generalised by Rodrigues' formula): `E = rot(axis, q)^T`.
    pub fn rotation(axis: &V3<f64>, q: T) -> Transform<T> {
        let (s, c) = (q.sin(), q.cos());
        let t = T::cst(1.0) - c;
        let [x, y, z] = *axis;
        // R = c I + s [a]x + (1 - c) a a^T rotates child coordinates into parent ones; E = R^T.
        let r: M3<T> = [
            [c + t * (x * x), t * (x * y) - s * z, t * (x * z) + s * y],
            [t * (y * x) + s * z, c + t * (y * y), t * (y * z) - s * x],
            [t * (z * x) - s * y, t * (z * y) + s * x, c + t * (z * z)],
        ];
        Transform {
            e: transpose(&r),
            r: zero3(),
        }
    }
    /// `X_J(q) X_T`: the joint transform of a rotation by `q` about the unit `axis` after the
    /// tree transform `x_tree` (RBDA (4.34) with Table 4.1's rotations). For a coordinate
    /// axis only two rows of `E_T` mix (RBDA's `rx`, `ry`, `rz`), which skips the zero products
    /// of the general Rodrigues form; the rotation leaves `r = r_T`.
    pub fn rotation_after(axis: &V3<f64>, q: T, x_tree: &Transform<f64>) -> Transform<T> {
        let coordinate = (0..3).find(|&k| axis[k].abs() == 1.0);
        let Some(k) = coordinate else {
            return Transform::rotation(axis, q).compose(&Transform::cst(x_tree));
        };
        let (mut s, c) = (q.sin(), q.cos());
        if axis[k] < 0.0 {
            s = -s;
        }
        // About axis k, rows a = k + 1 and b = k + 2 (cyclic) of E_T turn: E_J has
        // [c s; -s c] in those rows and columns.
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let t = &x_tree.e;
        let mut e: M3<T> = cst33(t);
        for col in 0..3 {
            e[a][col] = c * t[a][col] + s * t[b][col];
            e[b][col] = c * t[b][col] - s * t[a][col];
        }
        Transform {
            e,
            r: cst3(&x_tree.r),
        }
    }
    /// A translation by `d` along the unit `axis` (prismatic joint transform).
    pub fn translation(axis: &V3<f64>, d: T) -> Transform<T> {
        let mut x = Transform::identity();
        x.r = [d * axis[0], d * axis[1], d * axis[2]];
        x
    }
}

/// A rigid-body spatial inertia about a frame's origin: mass m, first moment h = m c and
/// rotational inertia about the origin `Ibar = I_c + m [c]x [c]x^T` (RBDA (2.62)-(2.63)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia<T> {
    /// Mass m.
    pub m: T,
    /// First moment of mass h = m c.
    pub h: V3<T>,
    /// Rotational inertia about the origin (symmetric).
    pub i: M3<T>,
}

impl<T: Scalar + Copy> Inertia<T> {
    /// The zero inertia.
    pub fn zero() -> Self {
        Inertia {
            m: T::cst(0.0),
            h: zero3(),
            i: [zero3(), zero3(), zero3()],
        }
    }
    /// A constant inertia lifted into `T`.
    pub fn cst(x: &Inertia<f64>) -> Self {
        Inertia {
            m: T::cst(x.m),
            h: cst3(&x.h),
            i: cst33(&x.i),
        }
    }
    /// `I m = (Ibar w + h x v, m v - h x w)` (RBDA (2.63)).
    pub fn apply(&self, v: &Motion<T>) -> Force<T> {
        Force {
            ang: add(&mul_mv(&self.i, &v.ang), &cross(&self.h, &v.lin)),
            lin: sub(&scale(&v.lin, self.m), &cross(&self.h, &v.ang)),
        }
    }
    /// `self + o`.
    pub fn add(&self, o: &Self) -> Self {
        Inertia {
            m: self.m + o.m,
            h: add(&self.h, &o.h),
            i: std::array::from_fn(|r| add(&self.i[r], &o.i[r])),
        }
    }
    /// `X^T I X`: this inertia, given in B-coordinates, expressed in A-coordinates for
    /// `X` from A to B (RBDA Table 2.8: `rbi(m, E^T h + m r, E^T Ibar E - r x (E^T h) x
    /// - (E^T h + m r) x r x)`).
    pub fn transform_back(&self, x: &Transform<T>) -> Inertia<T> {
        let eth = mul_mtv(&x.e, &self.h);
        let h = add(&eth, &scale(&x.r, self.m));
        let etie = mul_mm(&transpose(&x.e), &mul_mm(&self.i, &x.e));
        // -[r]x [E^T h]x - [h']x [r]x, entry by entry: [a]x [b]x = b a^T - (a . b) I.
        let (r, a) = (&x.r, &eth);
        let ra = dot(r, a);
        let hr = dot(&h, r);
        let i = std::array::from_fn(|p| {
            std::array::from_fn(|q| {
                let mut v = etie[p][q] - (a[p] * r[q]) - (r[p] * h[q]);
                if p == q {
                    v = v + ra + hr;
                }
                v
            })
        });
        Inertia { m: self.m, h, i }
    }
    /// The inertia as a 6x6 matrix acting on (w, v), for the articulated-body algorithm.
    pub fn to_matrix(&self) -> [[T; 6]; 6] {
        let z = T::cst(0.0);
        let h = &self.h;
        // [h]x
        let hx = [[z, -h[2], h[1]], [h[2], z, -h[0]], [-h[1], h[0], z]];
        std::array::from_fn(|r| {
            std::array::from_fn(|c| match (r < 3, c < 3) {
                (true, true) => self.i[r][c],
                (true, false) => hx[r][c - 3],
                (false, true) => -hx[r - 3][c],
                (false, false) => {
                    if r == c {
                        self.m
                    } else {
                        z
                    }
                }
            })
        })
    }
}

/// A 6x6 matrix on (angular, linear) coordinates: an articulated-body inertia (RBDA §7.1).
pub type M6<T> = [[T; 6]; 6];

/// `A m` for a 6x6 matrix mapping motions to forces.
pub fn m6_apply<T: Scalar + Copy>(a: &M6<T>, m: &Motion<T>) -> Force<T> {
    let v = m.to_array();
    let row = |r: usize| (1..6).fold(a[r][0] * v[0], |acc, c| acc + a[r][c] * v[c]);
    Force {
        ang: [row(0), row(1), row(2)],
        lin: [row(3), row(4), row(5)],
    }
}

/// `[r]x`, the cross-product matrix.
fn skew<T: Scalar + Copy>(r: &V3<T>) -> M3<T> {
    let z = T::cst(0.0);
    [[z, -r[2], r[1]], [r[2], z, -r[0]], [-r[1], r[0], z]]
}

/// `X^T A X`: an articulated inertia in B-coordinates expressed in A-coordinates, by blocks.
/// With `X = diag(E, E) Y`, `Y = [1 0; -[r]x 1]` and `Ā = diag(E, E)^T A diag(E, E)`, the
/// result is `[Ā11 - Ā12 [r]x + [r]x P, Ā12 + [r]x Ā22; P, Ā22]` with `P = Ā21 - Ā22 [r]x`
/// (RBDA §2.8's transform of a 6x6 inertia, written out so that no 6x6 product is formed).
pub fn m6_transform_back<T: Scalar + Copy>(a: &M6<T>, x: &Transform<T>) -> M6<T> {
    let block = |r0: usize, c0: usize| -> M3<T> {
        std::array::from_fn(|i| std::array::from_fn(|j| a[r0 + i][c0 + j]))
    };
    let et = transpose(&x.e);
    let rot = |b: &M3<T>| mul_mm(&et, &mul_mm(b, &x.e));
    let (a11, a12, a21, a22) = (
        rot(&block(0, 0)),
        rot(&block(0, 3)),
        rot(&block(3, 0)),
        rot(&block(3, 3)),
    );
    let rx = skew(&x.r);
    let sub33 = |p: &M3<T>, q: &M3<T>| -> M3<T> { std::array::from_fn(|i| sub(&p[i], &q[i])) };
    let add33 = |p: &M3<T>, q: &M3<T>| -> M3<T> { std::array::from_fn(|i| add(&p[i], &q[i])) };
    let p = sub33(&a21, &mul_mm(&a22, &rx));
    let c12 = add33(&a12, &mul_mm(&rx, &a22));
    let c11 = add33(&sub33(&a11, &mul_mm(&a12, &rx)), &mul_mm(&rx, &p));
    std::array::from_fn(|i| {
        std::array::from_fn(|j| match (i < 3, j < 3) {
            (true, true) => c11[i][j],
            (true, false) => c12[i][j - 3],
            (false, true) => p[i - 3][j],
            (false, false) => a22[i - 3][j - 3],
        })
    })
}
