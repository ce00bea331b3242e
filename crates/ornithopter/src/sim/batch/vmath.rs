//! Branch-free `atan2` and `sin_cos` for the batch engine's lanes.
//!
//! Each function works on one element and is `#[inline(always)]`, so that a loop over a
//! block of vehicles compiles to vector instructions (four f64 a register with AVX2)
//! inside the engine's `#[target_feature]` functions: there are no branches, only
//! selects. `FMA` chooses fused multiply-adds (the AVX2+FMA path) or a separate multiply
//! and add (the baseline x86-64 path, where `mul_add` would be a libm call).
//!
//! The algorithms are fdlibm's (the reference behind most libms): `sin_cos` reduces by
//! `k pi/2` with pi/2 split in three 33-bit parts (exact products for |k| < 2^20) and
//! evaluates fdlibm's degree-13 and degree-14 kernels; `atan2` reduces `|y/x|` to
//! `|t| < 7/16` with fdlibm's four breakpoints and its degree-21 odd polynomial. Arguments
//! with `|x| > 2^19 pi/2` (about 823,550 rad), where the three-part reduction runs out of
//! exact bits, fall back to libm lane by lane, as do non-finite arguments.
//!
//! Maximum error against the platform libm, measured by the tests below over the whole
//! range of doubles: see [`SIN_COS_MAX_ULP`] and [`ATAN2_MAX_ULP`].

// fdlibm's coefficients are kept digit for digit as published.
#![allow(clippy::excessive_precision)]

/// Largest difference, in units in the last place of the libm result, between
/// [`sin_cos`] and `f64::sin_cos`, as measured by this module's tests over the whole
/// range (random exponents from 2^-1074 to 2^1023, and dense sweeps of [-100, 100] and
/// near multiples of pi/2); the test fails above it. Below 1e-8 in magnitude `sin x = x`
/// and `cos x = 1` are exact to the ulp.
pub const SIN_COS_MAX_ULP: f64 = 1.0;

/// Largest difference, in ulps of the libm result, between [`atan2`] and `f64::atan2`,
/// as measured by this module's tests over all four quadrants and the whole range of
/// magnitudes (including zeros and infinities).
pub const ATAN2_MAX_ULP: f64 = 1.0;

#[inline(always)]
pub(crate) fn fmadd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// 1.5 * 2^52: adding and subtracting it rounds a double below 2^51 to an integer.
pub(crate) const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// Arguments at or above this magnitude go to libm (see the module documentation).
const REDUCE_MAX: f64 = 823_549.6;

const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)` without libm for `|x| < 823,549` rad; libm beyond (one lane at a time).
#[inline(always)]
pub fn sin_cos<const FMA: bool>(x: f64) -> (f64, f64) {
    if sin_cos_in_range(x) {
        sin_cos_poly::<FMA>(x)
    } else {
        x.sin_cos()
    }
}

/// Whether [`sin_cos_poly`] is valid at `x` (finite and `|x| < 823,549`).
#[inline(always)]
pub fn sin_cos_in_range(x: f64) -> bool {
    x.abs() < REDUCE_MAX
}

/// [`sin_cos`] without the libm fall-back: valid where [`sin_cos_in_range`] holds,
/// branch-free (so a loop over lanes vectorises).
#[inline(always)]
pub fn sin_cos_poly<const FMA: bool>(x: f64) -> (f64, f64) {
    // Round to nearest by the 1.5 * 2^52 trick: exact for |k| < 2^51, no libm `round`.
    let shifted = fmadd::<FMA>(x, INV_PIO2, SHIFTER);
    let kf = shifted - SHIFTER;
    // Each k * PIO2_i is exact (33 + 20 bits) and the first subtraction is exact; the
    // second is done as an exact two-sum, so `r + y` carries the reduced argument to
    // about 2^-150 (fdlibm's three-round reduction, without its branches).
    let t = x - kf * PIO2_1;
    let p2 = kf * PIO2_2;
    let hi = t - p2;
    let bb = hi - t;
    let e = (t - (hi - bb)) + (-p2 - bb);
    let lo = (e - kf * PIO2_3) - kf * PIO2_3T;
    let r = hi + lo;
    let y = (hi - r) + lo;
    let z = r * r;
    let v = z * r;
    let ps = fmadd::<FMA>(
        z,
        fmadd::<FMA>(z, fmadd::<FMA>(z, fmadd::<FMA>(z, S6, S5), S4), S3),
        S2,
    );
    // fdlibm's __kernel_sin and __kernel_cos with the tail `y`.
    let s = r - ((z * (0.5 * y - v * ps) - y) - v * S1);
    let pc = z * fmadd::<FMA>(
        z,
        fmadd::<FMA>(
            z,
            fmadd::<FMA>(z, fmadd::<FMA>(z, fmadd::<FMA>(z, C6, C5), C4), C3),
            C2,
        ),
        C1,
    );
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + (z * pc - r * y));
    // Quadrant from the low bits of k, read from the shifted double's mantissa (an
    // integer bit operation that vectorises, unlike a float-to-i64 conversion).
    let q = shifted.to_bits() & 3;
    let (sa, ca) = if q & 1 == 0 { (s, c) } else { (c, s) };
    let sn = if q & 2 == 0 { sa } else { -sa };
    let cn = if (q + 1) & 2 == 0 { ca } else { -ca };
    (sn, cn)
}

/// Largest `|delta|`, rad, for which [`sin_cos_rotate`] is used; beyond, the stage's
/// sine and cosine are computed from its angle with [`sin_cos`].
pub const ROTATE_MAX_RAD: f64 = 0.1;

/// Largest difference between [`sin_cos_rotate`] and libm's `sin_cos` of the exact sum
/// `theta0 + delta` (`|theta0| <= 50` rad, `|delta| <= ROTATE_MAX_RAD`), as measured by
/// this module's tests over angles whose sum is exact in double precision: an absolute
/// difference (the values are bounded by 1), one ulp of 1. The test fails above it.
pub const ROTATE_MAX_ABS_ERROR: f64 = f64::EPSILON;

// Taylor coefficients of sin d = d + d z (RS1 + z (RS2 + ...)) and cos d = 1 + z (RC1 + ...),
// z = d^2: for |d| <= 0.1 the first omitted terms, d^13/13! and d^12/12!, are below 1e-21.
const RS: [f64; 5] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
];
const RC: [f64; 5] = [
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
];

/// `(sin, cos)` of `theta0 + delta` from `(sin theta0, cos theta0)` = `(s0, c0)` by the
/// angle-addition formulas, with `sin delta` and `cos delta` by short polynomials: for
/// `|delta| <= ROTATE_MAX_RAD` (the caller checks) about a third of [`sin_cos_poly`]'s
/// operations. An RK4 stage's pitch angle is the step's plus `h/2 q` or `h q`, a small
/// turn, so stages 2 to 4 take their trigonometry this way from the step's. Branch-free.
#[inline(always)]
pub fn sin_cos_rotate<const FMA: bool>(s0: f64, c0: f64, delta: f64) -> (f64, f64) {
    let z = delta * delta;
    let ps = fmadd::<FMA>(
        z,
        fmadd::<FMA>(
            z,
            fmadd::<FMA>(z, fmadd::<FMA>(z, RS[4], RS[3]), RS[2]),
            RS[1],
        ),
        RS[0],
    );
    let pc = fmadd::<FMA>(
        z,
        fmadd::<FMA>(
            z,
            fmadd::<FMA>(z, fmadd::<FMA>(z, RC[4], RC[3]), RC[2]),
            RC[1],
        ),
        RC[0],
    );
    let sd = fmadd::<FMA>(delta * z, ps, delta);
    // cos d - 1, kept apart so that the rotation adds the small part last.
    let cm1 = z * pc;
    let s = fmadd::<FMA>(c0, sd, fmadd::<FMA>(s0, cm1, s0));
    let c = fmadd::<FMA>(-s0, sd, fmadd::<FMA>(c0, cm1, c0));
    (s, c)
}

/// Largest `|t|`, the tangent of the turn, for which [`atan2_rotate`] is used; beyond (or
/// for a turn of more than a right angle, or near the branch cut at +-pi), the stage's
/// angle is computed with [`atan2_poly`]. An RK4 stage's air velocity turns from stage
/// 1's by a few milliradians in ordinary flight (0.02 rad in 1 ms is a turn rate of
/// 20 rad/s).
pub const ATAN_ROTATE_MAX: f64 = 0.02;

/// `|a0|` at or below which [`atan2_rotate`] is used: the sum stays inside (-pi, pi], so
/// it takes the same branch as `atan2` of the new vector.
pub const ATAN_ROTATE_MAX_BASE_RAD: f64 = 3.0;

/// Largest difference, rad, between [`atan2_rotate`] and libm's `atan2` of the new vector,
/// when the base angle is libm's own, as measured by this module's tests (random base
/// vectors of magnitude 1e-3 to 1e3, base angles up to 3.1 rad and turns up to
/// [`ATAN_ROTATE_MAX`]; 20 million pairs gave the same worst case as the test's 2
/// million); the test fails above it. Two ulps of 1, one ulp of an angle beyond 2 rad.
pub const ATAN_ROTATE_MAX_ABS_ERROR: f64 = 2.0 * f64::EPSILON;

// Taylor coefficients of atan t = t + t z (AR0 + z (AR1 + ...)), z = t^2: for
// |t| <= ATAN_ROTATE_MAX the first omitted term, t^11 / 11, is below 2e-20 (relative to t,
// 1e-18).
const AR: [f64; 4] = [-1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0];

/// `atan2(y, x)` from a nearby vector's angle: `a0 = atan2(y0, x0)` plus the turn from
/// `(x0, y0)` to `(x, y)`, `atan(t)` with `t = (x0 y - y0 x) / (x0 x + y0 y)` by a short
/// polynomial. Returns the angle and whether the rotation applies (the turn's tangent
/// within [`ATAN_ROTATE_MAX`], the vectors less than a right angle apart, `|a0|` within
/// [`ATAN_ROTATE_MAX_BASE_RAD`]; false for any NaN); where it does not, the caller
/// computes the angle itself. One division against [`atan2_poly`]'s two, and a shorter
/// polynomial: RK4's stages 2 to 4 take their angle of attack this way from stage 1's.
/// Branch-free.
#[inline(always)]
pub fn atan2_rotate<const FMA: bool>(x0: f64, y0: f64, a0: f64, x: f64, y: f64) -> (f64, bool) {
    let (t, ok) = turn_tangent::<FMA>(x0, y0, a0, x, y);
    (turn_angle::<FMA>(t, a0), ok)
}

/// The tangent of the turn from `(x0, y0)` to `(x, y)`, `(x0 y - y0 x) / (x0 x + y0 y)`,
/// and whether [`turn_frac`] and [`atan2_rotate`] apply to it: the tangent within
/// [`ATAN_ROTATE_MAX`], the vectors less than a right angle apart, the base angle `a0`
/// within [`ATAN_ROTATE_MAX_BASE_RAD`] (false for any NaN). Branch-free.
#[inline(always)]
pub fn turn_tangent<const FMA: bool>(x0: f64, y0: f64, a0: f64, x: f64, y: f64) -> (f64, bool) {
    let cross = fmadd::<FMA>(x0, y, -(y0 * x));
    let dot = fmadd::<FMA>(x0, x, y0 * y);
    let t = cross / dot;
    let ok = (dot > 0.0) & (t.abs() <= ATAN_ROTATE_MAX) & (a0.abs() <= ATAN_ROTATE_MAX_BASE_RAD);
    (t, ok)
}

/// Largest difference between [`turn_frac`] and `base + k atan(t)` from libm's `atan`
/// (`|base| <= 1`, `0.1 <= k <= 10`, `|t| <= ATAN_ROTATE_MAX`), the bound this module's
/// tests hold it to: four ulps of 1 (the worst measured on 200,000 points: one ulp of 1).
pub const TURN_FRAC_MAX_ABS_ERROR: f64 = 4.0 * f64::EPSILON;

/// [`turn_frac`]'s coefficients for the factor `k`: `k`, then [`atan2_rotate`]'s
/// polynomial's times `k` (computed once an axis).
pub fn turn_coefs(k: f64) -> [f64; 5] {
    [k, AR[0] * k, AR[1] * k, AR[2] * k, AR[3] * k]
}

/// `base + k atan(t)` for a turn's tangent `t` (`|t| <= ATAN_ROTATE_MAX`), with `c` =
/// [`turn_coefs`]`(k)`: a grid fraction (`k` the axis's inverse spacing) straight from
/// the turn, without forming the angle first, which keeps the angle's addition off a
/// single vehicle's chain of dependent operations. The same polynomial as
/// [`atan2_rotate`], its coefficients times `k`.
#[inline(always)]
pub fn turn_frac<const FMA: bool>(t: f64, c: &[f64; 5], base: f64) -> f64 {
    let z = t * t;
    let p = fmadd::<FMA>(
        z * z,
        fmadd::<FMA>(z, c[4], c[3]),
        fmadd::<FMA>(z, c[2], c[1]),
    );
    fmadd::<FMA>(t * z, p, fmadd::<FMA>(t, c[0], base))
}

/// The angle `a0 + atan(t)` for a turn's tangent `t` from [`turn_tangent`] (`|t| <=
/// ATAN_ROTATE_MAX`): [`atan2_rotate`]'s value.
#[inline(always)]
pub fn turn_angle<const FMA: bool>(t: f64, a0: f64) -> f64 {
    let z = t * t;
    // Estrin's scheme: two levels of multiply-adds instead of Horner's four (the angle is
    // on a single vehicle's chain of dependent operations).
    let p = fmadd::<FMA>(
        z * z,
        fmadd::<FMA>(z, AR[3], AR[2]),
        fmadd::<FMA>(z, AR[1], AR[0]),
    );
    a0 + fmadd::<FMA>(t * z, p, t)
}

const ATANHI: [f64; 4] = [
    4.636_476_090_008_060_935_15e-1,
    std::f64::consts::FRAC_PI_4,
    9.827_937_232_473_290_540_82e-1,
    std::f64::consts::FRAC_PI_2,
];
const ATANLO: [f64; 4] = [
    2.269_877_745_296_168_709_24e-17,
    3.061_616_997_868_383_017_93e-17,
    1.390_331_103_123_099_845_16e-17,
    6.123_233_995_736_766_035_87e-17,
];
const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-1,
    -1.999_999_999_987_648_324_76e-1,
    1.428_571_427_250_346_637_11e-1,
    -1.111_111_040_546_235_578_80e-1,
    9.090_887_133_436_506_561_96e-2,
    -7.691_876_205_044_829_994_95e-2,
    6.661_073_137_387_531_206_69e-2,
    -5.833_570_133_790_573_486_45e-2,
    4.976_877_994_615_932_360_17e-2,
    -3.653_157_274_421_691_552_70e-2,
    1.628_582_011_536_578_236_23e-2,
];
const PI: f64 = std::f64::consts::PI;
const PI_LO: f64 = 1.224_646_799_147_353_207_2e-16;

/// `atan2(y, x)` without libm for finite arguments (libm for NaN and infinities).
#[inline(always)]
pub fn atan2<const FMA: bool>(y: f64, x: f64) -> f64 {
    if x.is_finite() && y.is_finite() {
        atan2_poly::<FMA>(y, x)
    } else {
        y.atan2(x)
    }
}

/// [`atan2`] without the libm fall-back: valid for finite arguments, branch-free.
#[inline(always)]
pub fn atan2_poly<const FMA: bool>(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // |y/x|, with 0/0 taken as 0 as libm does for atan2(+-0, +-0).
    let t = if ay == 0.0 { 0.0 } else { ay / ax };
    // fdlibm's argument reduction: one of five ranges, one division.
    let (num, den, hi, lo, reduced) = if t < 0.4375 {
        (t, 1.0, 0.0, 0.0, false)
    } else if t < 0.6875 {
        (2.0 * t - 1.0, 2.0 + t, ATANHI[0], ATANLO[0], true)
    } else if t < 1.1875 {
        (t - 1.0, t + 1.0, ATANHI[1], ATANLO[1], true)
    } else if t < 2.4375 {
        (
            t - 1.5,
            fmadd::<FMA>(1.5, t, 1.0),
            ATANHI[2],
            ATANLO[2],
            true,
        )
    } else {
        (-1.0, t, ATANHI[3], ATANLO[3], true)
    };
    let a = num / den;
    let z = a * a;
    let w = z * z;
    let s1 = z * fmadd::<FMA>(
        w,
        fmadd::<FMA>(
            w,
            fmadd::<FMA>(
                w,
                fmadd::<FMA>(w, fmadd::<FMA>(w, AT[10], AT[8]), AT[6]),
                AT[4],
            ),
            AT[2],
        ),
        AT[0],
    );
    let s2 = w * fmadd::<FMA>(
        w,
        fmadd::<FMA>(
            w,
            fmadd::<FMA>(w, fmadd::<FMA>(w, AT[9], AT[7]), AT[5]),
            AT[3],
        ),
        AT[1],
    );
    let p = a * (s1 + s2);
    let r = if reduced { hi - ((p - lo) - a) } else { a - p };
    // Quadrant: x < 0 (including -0) reflects about pi/2; the sign follows y.
    let r = if x.is_sign_negative() {
        PI - (r - PI_LO)
    } else {
        r
    };
    if y.is_sign_negative() {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rand::SeedableRng;

    fn ulps(got: f64, want: f64) -> f64 {
        if got == want || (got.is_nan() && want.is_nan()) {
            return 0.0;
        }
        let ulp = if want == 0.0 {
            f64::from_bits(1)
        } else {
            let b = want.abs().to_bits();
            f64::from_bits(b + 1) - want.abs()
        };
        (got - want).abs() / ulp
    }

    /// Doubles spread over the whole range: random sign, exponent and mantissa.
    fn any_double(rng: &mut rand_pcg::Pcg64) -> f64 {
        let bits: u64 = rng.random::<u64>() & !(0x7ff << 52);
        let exp: u64 = rng.random_range(0..2047);
        f64::from_bits(bits | (exp << 52))
    }

    fn check_sin_cos<const F: bool>(x: f64, worst: &mut f64) {
        let (s, c) = sin_cos::<F>(x);
        let (ws, wc) = x.sin_cos();
        let e = ulps(s, ws).max(ulps(c, wc));
        assert!(
            e <= SIN_COS_MAX_ULP,
            "sin_cos::<{F}>({x:e}) = ({s:e}, {c:e}), libm ({ws:e}, {wc:e}): {e} ulp"
        );
        *worst = worst.max(e);
    }

    fn sweep_sin_cos<const F: bool>() -> f64 {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut worst = 0.0f64;
        for _ in 0..400_000 {
            check_sin_cos::<F>(any_double(&mut rng), &mut worst);
        }
        for i in -1_000_000..=1_000_000 {
            check_sin_cos::<F>(i as f64 * 1e-4, &mut worst);
        }
        // Near multiples of pi/2 up to the fall-back bound, where the reduction matters.
        for k in (0..600_000i64).step_by(7) {
            let c = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [-1e-9, 0.0, 1e-9, 1e-3] {
                check_sin_cos::<F>(c + d, &mut worst);
                check_sin_cos::<F>(-c - d, &mut worst);
            }
        }
        for x in [0.0, -0.0, 1e-300, 5e-324, REDUCE_MAX, -REDUCE_MAX, 1e300] {
            check_sin_cos::<F>(x, &mut worst);
        }
        let (s, c) = sin_cos::<F>(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos::<F>(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        worst
    }

    #[test]
    fn val_sin_cos_within_the_stated_ulps_of_libm_over_the_whole_range() {
        let a = sweep_sin_cos::<false>();
        let b = sweep_sin_cos::<true>();
        eprintln!("sin_cos worst: {a} ulp (no FMA), {b} ulp (FMA)");
    }

    fn sweep_rotate<const F: bool>() -> f64 {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(13);
        let mut worst = 0.0f64;
        for _ in 0..2_000_000 {
            // theta0 a multiple of 2^-20 and delta of 2^-40 below 50 and 0.1: the sum is
            // exact, so libm's sin_cos of it is the reference to within its own 0.5 ulp.
            let t0 = rng.random_range(-50i64 << 20..=50i64 << 20) as f64 / (1u64 << 20) as f64;
            let d = rng.random_range(-(1i64 << 40) / 10..=(1i64 << 40) / 10) as f64
                / (1u64 << 40) as f64;
            let (s0, c0) = t0.sin_cos();
            let (s, c) = sin_cos_rotate::<F>(s0, c0, d);
            let (ws, wc) = (t0 + d).sin_cos();
            let e = (s - ws).abs().max((c - wc).abs());
            assert!(
                e <= ROTATE_MAX_ABS_ERROR,
                "sin_cos_rotate::<{F}>({t0} + {d}) = ({s:e}, {c:e}), libm ({ws:e}, {wc:e}): {e:e}"
            );
            worst = worst.max(e);
        }
        worst
    }

    #[test]
    fn val_sin_cos_rotate_within_the_stated_error_of_libm() {
        let a = sweep_rotate::<false>();
        let b = sweep_rotate::<true>();
        eprintln!("sin_cos_rotate worst: {a:e} (no FMA), {b:e} (FMA)");
    }

    fn sweep_atan2_rotate<const F: bool>() -> f64 {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        let mut worst = 0.0f64;
        let mut used = 0u32;
        for _ in 0..2_000_000 {
            let r0 = 10f64.powf(rng.random_range(-3.0..3.0));
            let a0: f64 = rng.random_range(-3.1..3.1);
            let (x0, y0) = (r0 * a0.cos(), r0 * a0.sin());
            // A turn of up to 1.5 times the limit and a change of length of up to 10 %.
            let d: f64 = rng.random_range(-0.03..0.03);
            let r = r0 * rng.random_range(0.9..1.1);
            let (x, y) = (r * (a0 + d).cos(), r * (a0 + d).sin());
            let (a, ok) = atan2_rotate::<F>(x0, y0, y0.atan2(x0), x, y);
            let want = y.atan2(x);
            let t = (x0 * y - y0 * x) / (x0 * x + y0 * y);
            assert_eq!(
                ok,
                t.abs() <= ATAN_ROTATE_MAX && y0.atan2(x0).abs() <= ATAN_ROTATE_MAX_BASE_RAD,
                "applies exactly as documented at ({x0:e}, {y0:e}) -> ({x:e}, {y:e})"
            );
            if ok {
                used += 1;
                let e = (a - want).abs();
                assert!(
                    e <= ATAN_ROTATE_MAX_ABS_ERROR,
                    "atan2_rotate::<{F}>(({x0:e}, {y0:e}) -> ({x:e}, {y:e})) = {a:e}, libm {want:e}: {e:e}"
                );
                worst = worst.max(e);
            }
        }
        assert!(
            used > 1_000_000,
            "the sweep exercises the rotation ({used})"
        );
        // The fraction form: base + k atan(t) against the same from libm's atan.
        let mut worst_frac = 0.0f64;
        for _ in 0..200_000 {
            let t: f64 = rng.random_range(-ATAN_ROTATE_MAX..=ATAN_ROTATE_MAX);
            let k: f64 = rng.random_range(0.1..10.0);
            let base: f64 = rng.random_range(-1.0..1.0);
            let got = turn_frac::<F>(t, &turn_coefs(k), base);
            let want = base + k * t.atan();
            let e = (got - want).abs();
            worst_frac = worst_frac.max(e);
            assert!(
                e <= TURN_FRAC_MAX_ABS_ERROR,
                "turn_frac::<{F}>({t:e}, {k}, {base}) = {got:e}, libm {want:e}: {e:e}"
            );
        }
        eprintln!("turn_frac::<{F}> worst: {worst_frac:e}");
        // Refused: a turn of more than a right angle, NaN, the base near the branch cut.
        assert!(!atan2_rotate::<F>(1.0, 0.0, 0.0, -1.0, 1e-3).1);
        assert!(!atan2_rotate::<F>(1.0, 0.0, 0.0, f64::NAN, 0.0).1);
        assert!(!atan2_rotate::<F>(-1.0, 1e-3, (1e-3f64).atan2(-1.0), -1.0, 2e-3).1);
        worst
    }

    #[test]
    fn val_atan2_rotate_within_the_stated_error_of_libm() {
        let a = sweep_atan2_rotate::<false>();
        let b = sweep_atan2_rotate::<true>();
        eprintln!("atan2_rotate worst: {a:e} (no FMA), {b:e} (FMA)");
    }

    fn check_atan2<const F: bool>(y: f64, x: f64, worst: &mut f64) {
        let got = atan2::<F>(y, x);
        let want = y.atan2(x);
        let e = ulps(got, want);
        assert!(
            e <= ATAN2_MAX_ULP,
            "atan2::<{F}>({y:e}, {x:e}) = {got:e}, libm {want:e}: {e} ulp"
        );
        *worst = worst.max(e);
    }

    fn sweep_atan2<const F: bool>() -> f64 {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut worst = 0.0f64;
        for _ in 0..400_000 {
            let (y, x) = (any_double(&mut rng), any_double(&mut rng));
            check_atan2::<F>(y, x, &mut worst);
        }
        // Flight-like magnitudes in all four quadrants, and the reduction breakpoints.
        for _ in 0..1_000_000 {
            let y: f64 = rng.random_range(-10.0..10.0);
            let x: f64 = rng.random_range(-10.0..10.0);
            check_atan2::<F>(y, x, &mut worst);
        }
        // The breakpoints and every range, at ordinary magnitudes and at the extremes where
        // the reduction's sums would overflow or fall into the subnormals unscaled.
        for mag in [1.0, 1.7e308, 2.0e307, 1e-300, 3e-310, 5e-322] {
            for t in [0.1, 0.4375, 0.5, 0.6875, 1.0, 1.1875, 1.5, 2.4375, 4.0, 1e6] {
                for d in [-1e-15, 0.0, 1e-15] {
                    for (sy, sx) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                        let (y, x) = if t > 1.0 {
                            (mag, mag / (t + d))
                        } else {
                            (mag * (t + d), mag)
                        };
                        check_atan2::<F>(sy * y, sx * x, &mut worst);
                    }
                }
            }
        }
        let specials = [
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            1.0,
            -1.0,
            1e308,
            -1e308,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for &y in &specials {
            for &x in &specials {
                check_atan2::<F>(y, x, &mut worst);
            }
        }
        assert!(atan2::<F>(f64::NAN, 1.0).is_nan() && atan2::<F>(1.0, f64::NAN).is_nan());
        worst
    }

    #[test]
    fn val_atan2_within_the_stated_ulps_of_libm_over_the_whole_range() {
        let a = sweep_atan2::<false>();
        let b = sweep_atan2::<true>();
        eprintln!("atan2 worst: {a} ulp (no FMA), {b} ulp (FMA)");
    }
}
