//! Lane vectors of any width, and the run-time choice of the instruction set they run on.
//!
//! The tracer steps the lanes of a wavelength bundle W at a time (4, 8 or 16): [`F`] is W
//! `f32` lanes as one value and [`M`] a mask of W lanes. Every operation is the lane-wise
//! IEEE-754 one (glam's four-lane operations, a quarter at a time); nothing fuses a multiply
//! into an add, approximates a reciprocal or reorders a sum. So each lane gets the same bits
//! at every width, and the same bits as the scalar code written with the same operations in
//! the same order. `max` and `min` are SSE's `maxps`/`minps` (`a > b ? a : b` and
//! `a < b ? a : b`, NaN included), not `f32::max`.
//!
//! Why quarters rather than one loop over W lanes for the compiler to vectorize: measured
//! (instruction counts of the default turntable's frame 0 at four lanes), the plain loops
//! cost 12 % more than glam's vectors, in the masks and blends; and sixteen-lane loops
//! compiled for AVX-512 were no faster than four SSE lanes (0.98–1.27 of their time).
//!
//! [`Level`] is the instruction set picked once per run from `GEMFIRE_SIMD` and what the CPU
//! reports: code generic over W runs inside [`Level::run`], which enters an AVX2 or AVX-512
//! context through `pulp`'s safe dispatch (so no `unsafe` here). Only code inlined into the
//! closure (`#[inline(always)]` down to the lane loops) is compiled for the wider set; what
//! it calls out of line runs at the baseline, and gives the same bits there too.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use glam::{BVec4A, Vec4};

/// The most lanes a step takes.
pub const MAX_LANES: usize = 16;

/// W `f32` lanes (W = 4, 8, 12 or 16), held as W / 4 of glam's four-lane vectors: each
/// operation is glam's on every quarter in turn, so at W = 4 it is exactly glam's code,
/// and at 8 and 16 the same instructions once per quarter, in the enclosing function's
/// encoding (VEX or EVEX under AVX2 and AVX-512). The quarters past W are never read.
#[derive(Clone, Copy, Debug)]
pub struct F<const W: usize>([Vec4; MAX_LANES / 4]);

/// A mask of W lanes, a quarter to a glam mask.
#[derive(Clone, Copy, Debug)]
pub struct M<const W: usize>([BVec4A; MAX_LANES / 4]);

impl<const W: usize> F<W> {
    const QUARTERS: usize = {
        assert!(W > 0 && W <= MAX_LANES && W.is_multiple_of(4));
        W / 4
    };

    /// `f` of each quarter.
    #[inline(always)]
    fn quarters(f: impl Fn(usize) -> Vec4) -> Self {
        let mut r = [Vec4::ZERO; MAX_LANES / 4];
        for (c, v) in r.iter_mut().enumerate().take(Self::QUARTERS) {
            *v = f(c);
        }
        F(r)
    }

    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: f32) -> Self {
        Self::quarters(|_| Vec4::splat(v))
    }

    /// Lane `q` is `f(q)`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> f32) -> Self {
        Self::quarters(|c| Vec4::new(f(4 * c), f(4 * c + 1), f(4 * c + 2), f(4 * c + 3)))
    }

    /// The lanes of an array.
    #[inline(always)]
    pub fn from_array(a: [f32; W]) -> Self {
        Self::quarters(|c| Vec4::from_slice(&a[4 * c..4 * c + 4]))
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; W] {
        let mut a = [0.0; W];
        for c in 0..Self::QUARTERS {
            self.0[c].write_to_slice(&mut a[4 * c..4 * c + 4]);
        }
        a
    }

    /// `f` of every pair of quarters.
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(Vec4, Vec4) -> Vec4) -> Self {
        Self::quarters(|c| f(self.0[c], o.0[c]))
    }

    /// Lane-wise `a > b ? a : b` (SSE's `maxps`, glam's `max`).
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, Vec4::max)
    }

    /// Lane-wise `a < b ? a : b` (SSE's `minps`, glam's `min`).
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        self.zip(o, Vec4::min)
    }

    /// `self.max(lo).min(hi)`, as glam's `clamp`.
    #[inline(always)]
    pub fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }

    /// Lane-wise absolute value (the sign bit cleared).
    #[inline(always)]
    pub fn abs(self) -> Self {
        Self::quarters(|c| self.0[c].abs())
    }

    /// Lane-wise correctly rounded square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        Self::quarters(|c| self.0[c].sqrt())
    }

    /// Lane-wise sign: ±1 by the sign bit, NaN for NaN (as `f32::signum`).
    #[inline(always)]
    pub fn signum(self) -> Self {
        Self::quarters(|c| self.0[c].signum())
    }

    /// `a` where `m`, else `b`.
    #[inline(always)]
    pub fn select(m: M<W>, a: Self, b: Self) -> Self {
        Self::quarters(|c| Vec4::select(m.0[c], a.0[c], b.0[c]))
    }

    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(Vec4, Vec4) -> BVec4A) -> M<W> {
        let mut m = [BVec4A::FALSE; MAX_LANES / 4];
        for (c, v) in m.iter_mut().enumerate().take(Self::QUARTERS) {
            *v = f(self.0[c], o.0[c]);
        }
        M(m)
    }

    /// Lane-wise `<`.
    #[inline(always)]
    pub fn lt(self, o: Self) -> M<W> {
        self.cmp(o, Vec4::cmplt)
    }

    /// Lane-wise `<=`.
    #[inline(always)]
    pub fn le(self, o: Self) -> M<W> {
        self.cmp(o, Vec4::cmple)
    }

    /// Lane-wise `>`.
    #[inline(always)]
    pub fn gt(self, o: Self) -> M<W> {
        self.cmp(o, Vec4::cmpgt)
    }

    /// Lane-wise `>=`.
    #[inline(always)]
    pub fn ge(self, o: Self) -> M<W> {
        self.cmp(o, Vec4::cmpge)
    }

    /// Lanes `4c..4c + 4` as glam's vector.
    #[inline(always)]
    pub fn quarter(self, c: usize) -> Vec4 {
        self.0[c]
    }
}

/// Four lanes from glam's vector.
impl From<Vec4> for F<4> {
    #[inline(always)]
    fn from(v: Vec4) -> F<4> {
        F::quarters(|_| v)
    }
}

impl<const W: usize> std::ops::Index<usize> for F<W> {
    type Output = f32;
    #[inline(always)]
    fn index(&self, q: usize) -> &f32 {
        &self.0[q / 4][q % 4]
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const W: usize> $tr for F<W> {
            type Output = F<W>;
            #[inline(always)]
            fn $f(self, o: F<W>) -> F<W> {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const W: usize> Neg for F<W> {
    type Output = F<W>;
    #[inline(always)]
    fn neg(self) -> F<W> {
        F::quarters(|c| -self.0[c])
    }
}

impl<const W: usize> M<W> {
    /// No lane set.
    #[inline(always)]
    pub fn none() -> Self {
        M([BVec4A::FALSE; MAX_LANES / 4])
    }

    /// Every lane set.
    #[inline(always)]
    pub fn all() -> Self {
        M([BVec4A::TRUE; MAX_LANES / 4])
    }

    /// The lanes as bits, lane 0 lowest.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        let mut b = 0;
        for c in 0..F::<W>::QUARTERS {
            b |= self.0[c].bitmask() << (4 * c);
        }
        b
    }

    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.bits() != 0
    }

    /// Whether lane `q` is set.
    #[inline(always)]
    pub fn test(self, q: usize) -> bool {
        self.0[q / 4].test(q % 4)
    }

    /// The mask of the set bits of `bits`.
    #[inline(always)]
    pub fn from_bits(bits: u32) -> Self {
        let mut m = [BVec4A::FALSE; MAX_LANES / 4];
        for (c, v) in m.iter_mut().enumerate().take(F::<W>::QUARTERS) {
            let b = |k: u32| bits & (1 << (4 * c as u32 + k)) != 0;
            *v = BVec4A::new(b(0), b(1), b(2), b(3));
        }
        M(m)
    }
}

impl<const W: usize> M<W> {
    /// `f` of each quarter of `self` and `o`.
    #[inline(always)]
    fn zip(self, o: M<W>, f: impl Fn(BVec4A, BVec4A) -> BVec4A) -> M<W> {
        let mut m = self.0;
        for (v, o) in m.iter_mut().zip(o.0).take(F::<W>::QUARTERS) {
            *v = f(*v, o);
        }
        M(m)
    }
}

impl<const W: usize> BitAnd for M<W> {
    type Output = M<W>;
    #[inline(always)]
    fn bitand(self, o: M<W>) -> M<W> {
        self.zip(o, |a, b| a & b)
    }
}

impl<const W: usize> BitOr for M<W> {
    type Output = M<W>;
    #[inline(always)]
    fn bitor(self, o: M<W>) -> M<W> {
        self.zip(o, |a, b| a | b)
    }
}

impl<const W: usize> Not for M<W> {
    type Output = M<W>;
    #[inline(always)]
    fn not(self) -> M<W> {
        self.zip(self, |a, _| !a)
    }
}

/// The instruction set lane steps run on, chosen once per run.
#[derive(Clone, Copy, Debug)]
pub enum Level {
    /// The baseline of the target (SSE2 on x86-64, NEON on aarch64): steps of 4.
    Base,
    /// AVX2 and FMA (x86-64-v3): steps of 8. (FMA is enabled but never emitted: nothing here
    /// asks for a fused multiply-add, and the compiler does not contract on its own.)
    #[cfg(target_arch = "x86_64")]
    Avx2(pulp::x86::V3),
    /// AVX-512 F/VL/BW/DQ/CD (x86-64-v4): steps of 16.
    #[cfg(target_arch = "x86_64")]
    Avx512(pulp::x86::V4),
}

/// What runs at a [`Level`]: one function generic over the lane count.
pub trait Wide {
    /// What the run returns.
    type Output;
    /// The work at W lanes to a step.
    fn run<const W: usize>(self) -> Self::Output;
}

impl Level {
    /// AVX2, if this CPU has it.
    pub fn avx2() -> Option<Level> {
        #[cfg(target_arch = "x86_64")]
        {
            pulp::x86::V3::try_new().map(Level::Avx2)
        }
        #[cfg(not(target_arch = "x86_64"))]
        None
    }

    /// AVX-512, if this CPU has it.
    pub fn avx512() -> Option<Level> {
        #[cfg(target_arch = "x86_64")]
        {
            pulp::x86::V4::try_new().map(Level::Avx512)
        }
        #[cfg(not(target_arch = "x86_64"))]
        None
    }

    /// Lanes to a step.
    pub fn lanes(self) -> usize {
        match self {
            Level::Base => 4,
            #[cfg(target_arch = "x86_64")]
            Level::Avx2(_) => 8,
            #[cfg(target_arch = "x86_64")]
            Level::Avx512(_) => 16,
        }
    }

    /// Runs `op` at this level's width, compiled for its instruction set.
    #[inline(always)]
    pub fn run<O: Wide>(self, op: O) -> O::Output {
        match self {
            Level::Base => op.run::<4>(),
            #[cfg(target_arch = "x86_64")]
            Level::Avx2(v3) => v3.vectorize(At::<O, 8>(op)),
            #[cfg(target_arch = "x86_64")]
            Level::Avx512(v4) => v4.vectorize(At::<O, 16>(op)),
        }
    }
}

/// `op` at W lanes as the nullary function `vectorize` compiles for its instruction set:
/// its `call` must be inlined there, which a closure's cannot be asked to be.
#[cfg(target_arch = "x86_64")]
struct At<O, const W: usize>(O);

#[cfg(target_arch = "x86_64")]
impl<O: Wide, const W: usize> pulp::NullaryFnOnce for At<O, W> {
    type Output = O::Output;
    #[inline(always)]
    fn call(self) -> O::Output {
        self.0.run::<W>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The comparisons and `max`/`min` are SSE's, NaN included; masks become bits lane 0
    /// lowest.
    #[test]
    fn lanes_behave_as_sse() {
        let a = F::<4>::from_array([1.0, f32::NAN, 3.0, -0.0]);
        let b = F::<4>::from_array([2.0, 0.0, f32::NAN, 0.0]);
        let max = a.max(b).to_array();
        assert_eq!(max[0], 2.0);
        assert_eq!(max[1], 0.0);
        assert!(max[2].is_nan());
        assert_eq!(max[3].to_bits(), 0.0f32.to_bits());
        assert_eq!(a.lt(b).bits(), 0b0001);
        assert_eq!(a.ge(b).bits(), 0b1000);
        assert_eq!(M::<16>::from_bits(0xa5c3).bits(), 0xa5c3);
        assert!(F::select(M::from_bits(0b10), a, b)[1].is_nan());
        let wide = F::<16>::from_fn(|q| q as f32);
        assert_eq!(wide.to_array()[13], 13.0);
        assert_eq!((wide * wide)[15], 225.0);
    }
}
