//! Lanes: several independent `f64` computations in lockstep ([`F64s`], vectorised by the
//! compiler), for the sweep's rollouts ([`crate::lane_dynamics`]).
//!
//! Every operation of a [`Lane`] is elementwise and is the same IEEE-754 operation on each
//! element (`+ - * /`, `sqrt`, `abs`, comparisons, selections, exponent-field arithmetic), and
//! Rust never contracts `a * b + c` into a fused multiply-add, so element `i` of a lane
//! computation is bit-for-bit the scalar computation (`f64`, also a [`Lane`]) on the inputs of
//! element `i`, whatever the instruction set. Branches are written as masks and selections
//! ([`Lane::select`]): a lane computes both sides and keeps one, which gives the same bits as
//! the scalar branch it replaces. A side that is rarely needed (a degenerate heading, say) is
//! only computed when some element needs it ([`Mask::any`]).
//!
//! The standard library's `exp` and `atan` (libm) are not lane functions, so the lanes use
//! [`exp`] and [`atan`] below, written over [`Lane`] with no table and no data-dependent branch: the
//! classic fdlibm algorithms (range reduction and polynomial), with their branches on the
//! argument turned into selections of constants. Both are within 1 ulp of the exact result.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use nalgebra::Vector3;

/// The result of a lane comparison: one truth value per element.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Whether some element is true.
    fn any(self) -> bool;
    /// Whether every element is true.
    fn all(self) -> bool;
}

impl Mask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }

    #[inline(always)]
    fn all(self) -> bool {
        self
    }
}

/// One or several `f64` computed in lockstep, each exactly as a lone `f64` would be.
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// One truth value per element.
    type Mask: Mask;
    /// Number of elements.
    const WIDTH: usize;

    /// Every element `v`.
    fn splat(v: f64) -> Self;
    /// Element `i` is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Element `i` (`i < WIDTH`).
    fn get(self, i: usize) -> f64;
    /// Elementwise square root (correctly rounded).
    fn sqrt(self) -> Self;
    /// Elementwise absolute value.
    fn abs(self) -> Self;
    /// Elementwise `|self|` with the sign bit of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// Elementwise `self 2^k` by adding `k` to the exponent field, for `k` integral with
    /// `|k| < 2^51` and a result that stays normal (no rounding, no check).
    fn add_exponent(self, k: Self) -> Self;
    /// Elementwise `self < rhs`.
    fn less(self, rhs: Self) -> Self::Mask;
    /// Elementwise `self <= rhs`.
    fn less_eq(self, rhs: Self) -> Self::Mask;
    /// Elementwise `self > rhs`.
    fn greater(self, rhs: Self) -> Self::Mask;
    /// Elementwise `self >= rhs`.
    fn greater_eq(self, rhs: Self) -> Self::Mask;
    /// Elementwise `self == rhs`.
    fn equal(self, rhs: Self) -> Self::Mask;
    /// Elementwise NaN test.
    fn is_nan(self) -> Self::Mask;
    /// Elementwise `if mask { yes } else { no }`.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
}

/// `1.5 * 2^52`: adding it to a number of magnitude below `2^51` rounds that number to an
/// integer (to nearest, ties to even) and leaves the integer in the low bits of the sum.
const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0;

/// `x * 2^k` through the bits: `k` integral, `|k| < 2^51`.
#[inline(always)]
fn add_exponent_bits(x: f64, k: f64) -> f64 {
    let k_bits = (k + ROUNDING_MAGIC)
        .to_bits()
        .wrapping_sub(ROUNDING_MAGIC.to_bits());
    f64::from_bits(x.to_bits().wrapping_add(k_bits << 52))
}

impl Lane for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }

    #[inline(always)]
    fn get(self, _i: usize) -> f64 {
        self
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }

    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }

    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }

    #[inline(always)]
    fn add_exponent(self, k: Self) -> Self {
        add_exponent_bits(self, k)
    }

    #[inline(always)]
    fn less(self, rhs: Self) -> bool {
        self < rhs
    }

    #[inline(always)]
    fn less_eq(self, rhs: Self) -> bool {
        self <= rhs
    }

    #[inline(always)]
    fn greater(self, rhs: Self) -> bool {
        self > rhs
    }

    #[inline(always)]
    fn greater_eq(self, rhs: Self) -> bool {
        self >= rhs
    }

    #[inline(always)]
    fn equal(self, rhs: Self) -> bool {
        self == rhs
    }

    #[inline(always)]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }

    #[inline(always)]
    fn select(mask: bool, yes: Self, no: Self) -> Self {
        if mask { yes } else { no }
    }
}

/// `N` elements of `f64` advanced in lockstep; every operation is elementwise (and written so
/// that the compiler turns it into vector instructions).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct F64s<const N: usize>(pub [f64; N]);

/// The mask of [`F64s`]: all bits set (true) or clear (false) per element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct M64s<const N: usize>([u64; N]);

impl<const N: usize> M64s<N> {
    #[inline(always)]
    fn from_bools(f: impl Fn(usize) -> bool) -> Self {
        let mut m = [0u64; N];
        for (i, m) in m.iter_mut().enumerate() {
            *m = if f(i) { u64::MAX } else { 0 };
        }
        Self(m)
    }

    /// Element `i`.
    #[inline(always)]
    pub fn get(self, i: usize) -> bool {
        self.0[i] != 0
    }

    /// Bit `i` set where element `i` is true (`N <= 64`).
    #[inline(always)]
    pub fn bitmask(self) -> u64 {
        let mut bits = 0;
        for (i, m) in self.0.iter().enumerate() {
            bits |= (m & 1) << i;
        }
        bits
    }
}

impl<const N: usize> BitAnd for M64s<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(mut self, rhs: Self) -> Self {
        for (a, b) in self.0.iter_mut().zip(rhs.0) {
            *a &= b;
        }
        self
    }
}

impl<const N: usize> BitOr for M64s<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(mut self, rhs: Self) -> Self {
        for (a, b) in self.0.iter_mut().zip(rhs.0) {
            *a |= b;
        }
        self
    }
}

impl<const N: usize> Not for M64s<N> {
    type Output = Self;
    #[inline(always)]
    fn not(mut self) -> Self {
        for a in &mut self.0 {
            *a = !*a;
        }
        self
    }
}

impl<const N: usize> Mask for M64s<N> {
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |acc, m| acc | m) != 0
    }

    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |acc, m| acc & m) == u64::MAX
    }
}

impl<const N: usize> F64s<N> {
    #[inline(always)]
    fn map(mut self, f: impl Fn(f64) -> f64) -> Self {
        for a in &mut self.0 {
            *a = f(*a);
        }
        self
    }

    #[inline(always)]
    fn zip(mut self, rhs: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        for (a, b) in self.0.iter_mut().zip(rhs.0) {
            *a = f(*a, b);
        }
        self
    }
}

macro_rules! elementwise_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for F64s<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                self.zip(rhs, |a, b| a $op b)
            }
        }
    };
}

elementwise_op!(Add, add, +);
elementwise_op!(Sub, sub, -);
elementwise_op!(Mul, mul, *);
elementwise_op!(Div, div, /);

impl<const N: usize> Neg for F64s<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> Lane for F64s<N> {
    type Mask = M64s<N>;
    const WIDTH: usize = N;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self([v; N])
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut v = [0.0; N];
        for (i, v) in v.iter_mut().enumerate() {
            *v = f(i);
        }
        Self(v)
    }

    #[inline(always)]
    fn get(self, i: usize) -> f64 {
        self.0[i]
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }

    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        self.zip(sign, f64::copysign)
    }

    #[inline(always)]
    fn add_exponent(self, k: Self) -> Self {
        self.zip(k, add_exponent_bits)
    }

    #[inline(always)]
    fn less(self, rhs: Self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i] < rhs.0[i])
    }

    #[inline(always)]
    fn less_eq(self, rhs: Self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i] <= rhs.0[i])
    }

    #[inline(always)]
    fn greater(self, rhs: Self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i] > rhs.0[i])
    }

    #[inline(always)]
    fn greater_eq(self, rhs: Self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i] >= rhs.0[i])
    }

    #[inline(always)]
    fn equal(self, rhs: Self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i] == rhs.0[i])
    }

    #[inline(always)]
    fn is_nan(self) -> M64s<N> {
        M64s::from_bools(|i| self.0[i].is_nan())
    }

    #[inline(always)]
    fn select(mask: M64s<N>, yes: Self, no: Self) -> Self {
        let mut out = [0.0; N];
        for (i, out) in out.iter_mut().enumerate() {
            let m = mask.0[i];
            *out = f64::from_bits((yes.0[i].to_bits() & m) | (no.0[i].to_bits() & !m));
        }
        Self(out)
    }
}

/// A 3-vector of lanes (`x`, `y`, `z` each a [`Lane`]): element `i` of every component is one
/// vector. Its operations are those of nalgebra's `Vector3<f64>`, in the same order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3<L> {
    /// First component.
    pub x: L,
    /// Second component.
    pub y: L,
    /// Third component.
    pub z: L,
}

impl<L: Lane> Vec3<L> {
    /// `(x, y, z)`.
    #[inline(always)]
    pub fn new(x: L, y: L, z: L) -> Self {
        Self { x, y, z }
    }

    /// The zero vector.
    #[inline(always)]
    pub fn zeros() -> Self {
        Self::splat(&Vector3::zeros())
    }

    /// `v` in every element.
    #[inline(always)]
    pub fn splat(v: &Vector3<f64>) -> Self {
        Self::new(L::splat(v.x), L::splat(v.y), L::splat(v.z))
    }

    /// Element `i` as a nalgebra vector.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Vector3<f64> {
        Vector3::new(self.x.get(i), self.y.get(i), self.z.get(i))
    }

    /// `self * s` componentwise.
    #[inline(always)]
    pub fn scale(&self, s: L) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }

    /// `(x * b.x + y * b.y) + z * b.z`.
    #[inline(always)]
    pub fn dot(&self, b: &Self) -> L {
        self.x * b.x + self.y * b.y + self.z * b.z
    }

    /// `self . self`.
    #[inline(always)]
    pub fn norm_squared(&self) -> L {
        self.dot(self)
    }

    /// `sqrt(self . self)`.
    #[inline(always)]
    pub fn norm(&self) -> L {
        self.norm_squared().sqrt()
    }

    /// `self x b`.
    #[inline(always)]
    pub fn cross(&self, b: &Self) -> Self {
        Self::new(
            self.y * b.z - self.z * b.y,
            self.z * b.x - self.x * b.z,
            self.x * b.y - self.y * b.x,
        )
    }

    /// Componentwise `if mask { yes } else { no }`.
    #[inline(always)]
    pub fn select(mask: L::Mask, yes: &Self, no: &Self) -> Self {
        Self::new(
            L::select(mask, yes.x, no.x),
            L::select(mask, yes.y, no.y),
            L::select(mask, yes.z, no.z),
        )
    }
}

impl<L: Lane> Add for Vec3<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Self::new(self.x + b.x, self.y + b.y, self.z + b.z)
    }
}

impl<L: Lane> Sub for Vec3<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Self::new(self.x - b.x, self.y - b.y, self.z - b.z)
    }
}

/// `exp(x)` elementwise, within 1 ulp of the exact value (fdlibm's `e_exp.c` algorithm).
///
/// Reduction `x = k ln2 + r`, `|r| <= ln2 / 2`, with `k = round(x / ln2)` and `ln2` split in
/// a 32-bit head (so `k ln2_hi` is exact) and a tail; `exp(r) = 1 + r + r c / (2 - c)` with
/// `c = r - r^2 P(r^2)` the Remez approximation of degree 5; the result scaled by `2^k` in the
/// exponent field (in two steps below `2^-1021`, so a subnormal result is rounded once).
/// `exp(x) = +inf` for `x > 709.78...`, `+0` for `x < -745.13...`, NaN for NaN.
#[inline(always)]
pub fn exp<L: Lane>(x: L) -> L {
    const OVERFLOW: f64 = f64::from_bits(0x4086_2e42_fefa_39ef); // 709.78..., ln(f64::MAX)
    const UNDERFLOW: f64 = f64::from_bits(0xc087_4910_d52d_3051); // -745.13..., ln(2^-1075)
    const INV_LN2: f64 = f64::from_bits(0x3ff7_1547_652b_82fe);
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 32 significant bits
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
    const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
    const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
    const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
    const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);
    const TWO_M1000: f64 = f64::from_bits(0x0170_0000_0000_0000); // 2^-1000
    let s = L::splat;
    let overflow = x.greater(s(OVERFLOW));
    let underflow = x.less(s(UNDERFLOW));
    let nan = x.is_nan();
    // keep the reduction in range; those elements are replaced at the end
    let x_in = L::select(overflow | underflow | nan, s(0.0), x);
    let k = (x_in * s(INV_LN2) + s(ROUNDING_MAGIC)) - s(ROUNDING_MAGIC);
    let hi = x_in - k * s(LN2_HI);
    let lo = k * s(LN2_LO);
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (s(P1) + t * (s(P2) + t * (s(P3) + t * (s(P4) + t * s(P5)))));
    let y = s(1.0) - ((lo - (r * c) / (s(2.0) - c)) - hi);
    let subnormal = k.less(s(-1021.0));
    let scaled = L::select(
        subnormal,
        y.add_exponent(k + s(1000.0)) * s(TWO_M1000),
        y.add_exponent(k),
    );
    let special = L::select(overflow, s(f64::INFINITY), s(0.0));
    let special = L::select(nan, x + x, special);
    L::select(overflow | underflow | nan, special, scaled)
}

/// `atan(x)` elementwise, within 1 ulp of the exact value (fdlibm's `s_atan.c` algorithm).
///
/// On `t = |x|`, reduced to `|t'| <= 7/16` by `atan(t) = atan(c) + atan(t')`,
/// `t' = (t - c) / (1 + c t)` for `c = 0, 1/2, 1, 3/2, inf` by the interval of `t`
/// (break points `7/16, 11/16, 19/16, 39/16`; `atan(c)` in two parts), then
/// `atan(t') = t' - t' (s_1 + s_2)` with the odd and even halves of a degree-11 polynomial in
/// `t'^2`; the sign of `x` restored at the end. The interval's constants are selected per
/// element, so there is no branch. `atan(+-inf) = +-pi/2`, NaN for NaN.
#[inline(always)]
pub fn atan<L: Lane>(x: L) -> L {
    const ATAN_HI: [f64; 4] = [
        f64::from_bits(0x3fdd_ac67_0561_bb4f), // atan(1/2), head
        f64::from_bits(0x3fe9_21fb_5444_2d18), // atan(1)
        f64::from_bits(0x3fef_730b_d281_f69b), // atan(3/2)
        f64::from_bits(0x3ff9_21fb_5444_2d18), // atan(inf) = pi/2
    ];
    const ATAN_LO: [f64; 4] = [
        f64::from_bits(0x3c7a_2b7f_222f_65e2), // atan(1/2) - head
        f64::from_bits(0x3c81_a626_3314_5c07),
        f64::from_bits(0x3c70_0788_7af0_cbbd),
        f64::from_bits(0x3c91_a626_3314_5c07),
    ];
    const AT: [f64; 11] = [
        f64::from_bits(0x3fd5_5555_5555_550d),
        f64::from_bits(0xbfc9_9999_9998_ebc4),
        f64::from_bits(0x3fc2_4924_9200_83ff),
        f64::from_bits(0xbfbc_71c6_fe23_1671),
        f64::from_bits(0x3fb7_45cd_c54c_206e),
        f64::from_bits(0xbfb3_b0f2_af74_9a6d),
        f64::from_bits(0x3fb1_0d66_a0d0_3d51),
        f64::from_bits(0xbfad_de2d_52de_fd9a),
        f64::from_bits(0x3fa9_7b4b_2476_0deb),
        f64::from_bits(0xbfa2_b444_2c6a_6c2f),
        f64::from_bits(0x3f90_ad3a_e322_da11),
    ];
    let s = L::splat;
    let t = x.abs();
    // interval of t: [0, 7/16), [7/16, 11/16), [11/16, 19/16), [19/16, 39/16), [39/16, inf]
    let i0 = t.greater_eq(s(0.4375));
    let i1 = t.greater_eq(s(0.6875));
    let i2 = t.greater_eq(s(1.1875));
    let i3 = t.greater_eq(s(2.4375));
    let pick = |c: [f64; 5]| pick_interval([i0, i1, i2, i3], c);
    // t' = (a t - b) / (c + d t): t, (2t - 1)/(2 + t), (t - 1)/(1 + t), (t - 1.5)/(1 + 1.5 t),
    // and -1/t (selected whole, so that t = inf gives -0 rather than 0 * inf)
    let (a, b) = (
        pick([1.0, 2.0, 1.0, 1.0, 0.0]),
        pick([0.0, 1.0, 1.0, 1.5, 0.0]),
    );
    let (c, d) = (
        pick([1.0, 2.0, 1.0, 1.0, 0.0]),
        pick([0.0, 1.0, 1.0, 1.5, 0.0]),
    );
    let num = L::select(i3, s(-1.0), a * t - b);
    let den = L::select(i3, t, c + d * t);
    let r = num / den;
    let hi = pick([0.0, ATAN_HI[0], ATAN_HI[1], ATAN_HI[2], ATAN_HI[3]]);
    let lo = pick([0.0, ATAN_LO[0], ATAN_LO[1], ATAN_LO[2], ATAN_LO[3]]);
    let z = r * r;
    let w = z * z;
    let s1 = z
        * (s(AT[0])
            + w * (s(AT[2]) + w * (s(AT[4]) + w * (s(AT[6]) + w * (s(AT[8]) + w * s(AT[10]))))));
    let s2 = w * (s(AT[1]) + w * (s(AT[3]) + w * (s(AT[5]) + w * (s(AT[7]) + w * s(AT[9])))));
    let base = hi - ((r * (s1 + s2) - lo) - r);
    base.copysign(x)
}

/// `c[j]` in the elements whose interval is `j`: the last `j` with `above[j - 1]` (the masks
/// are nested), `c[0]` where none is set.
#[inline(always)]
fn pick_interval<L: Lane>(above: [L::Mask; 4], c: [f64; 5]) -> L {
    let mut v = L::splat(c[0]);
    for (mask, c) in above.into_iter().zip(&c[1..]) {
        v = L::select(mask, L::splat(*c), v);
    }
    v
}
