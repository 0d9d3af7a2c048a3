//! Simulated time: [`SimTime`] instants and [`SimDuration`] spans.
//!
//! Both are integer nanosecond counts held in a `u64`, so arithmetic is
//! exact and identical on every platform. A `u64` of nanoseconds covers
//! about 584 years, far beyond any scenario; exceeding it is reported by the
//! `checked_*` methods and makes the plain operators panic.
//!
//! Conversions from `f64` seconds round to the nearest nanosecond and reject
//! values that are not finite, negative, or too large, with a [`TimeError`].

use std::fmt;
use std::ops::{Add, AddAssign, Mul, Sub, SubAssign};

use serde::{Deserialize, Serialize};

/// Nanoseconds in one second.
const NANOS_PER_SEC: u64 = 1_000_000_000;

/// Why an `f64` number of seconds could not be turned into simulated time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimeError {
    /// The value was NaN or infinite.
    #[error("time value {0:?} s is not finite")]
    NotFinite(f64),
    /// The value was below zero.
    #[error("time value {0:?} s is negative")]
    Negative(f64),
    /// The value does not fit in `u64` nanoseconds (about 584 years).
    #[error("time value {0:?} s exceeds the representable range (about 584 years of nanoseconds)")]
    Overflow(f64),
}

/// Converts seconds to the nearest whole nanosecond.
///
/// The integer and fractional parts are converted separately, so values
/// well above 2^53 ns (about 104 days) still keep their sub-second digits as
/// well as the `f64` input itself allows. Ties round away from zero.
fn secs_f64_to_nanos(s: f64) -> Result<u64, TimeError> {
    if !s.is_finite() {
        return Err(TimeError::NotFinite(s));
    }
    if s < 0.0 {
        return Err(TimeError::Negative(s));
    }
    let whole = s.trunc();
    // `s - whole` is exact for finite non-negative `s`.
    let frac_ns = ((s - whole) * 1e9).round();
    // Any `whole` at or above 2^64 saturates here and then overflows below.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let whole_secs = whole as u64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let frac_ns = frac_ns as u64; // in 0..=1_000_000_000
    whole_secs
        .checked_mul(NANOS_PER_SEC)
        .and_then(|ns| ns.checked_add(frac_ns))
        .ok_or(TimeError::Overflow(s))
}

/// Writes a nanosecond count as seconds.
///
/// Without a precision the output is exact, with trailing zeros of the
/// fraction removed (`5s`, `5.01s`, `0.000000001s`). With a precision
/// (`{:.3}`) the value is rounded to that many decimals (`5.010s`). Width,
/// fill and alignment are honoured.
fn fmt_nanos_as_secs(ns: u64, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    let text = match f.precision() {
        Some(digits) => {
            #[allow(clippy::cast_precision_loss)]
            let secs = ns as f64 / 1e9;
            format!("{secs:.digits$}s")
        }
        None => {
            let whole = ns / NANOS_PER_SEC;
            let frac = ns % NANOS_PER_SEC;
            if frac == 0 {
                format!("{whole}s")
            } else {
                let digits = format!("{frac:09}");
                format!("{whole}.{}s", digits.trim_end_matches('0'))
            }
        }
    };
    pad(f, &text)
}

/// Writes `text` honouring the formatter's width, fill and alignment (but not
/// its precision, which the caller has already applied).
fn pad(f: &mut fmt::Formatter<'_>, text: &str) -> fmt::Result {
    let len = text.chars().count();
    let width = f.width().unwrap_or(0);
    if len >= width {
        return f.write_str(text);
    }
    let gap = width - len;
    let (before, after) = match f.align() {
        Some(fmt::Alignment::Left) => (0, gap),
        Some(fmt::Alignment::Center) => (gap / 2, gap - gap / 2),
        // Numbers read best right-aligned, so that is the default.
        Some(fmt::Alignment::Right) | None => (gap, 0),
    };
    let fill = f.fill();
    for _ in 0..before {
        fmt::Write::write_char(f, fill)?;
    }
    f.write_str(text)?;
    for _ in 0..after {
        fmt::Write::write_char(f, fill)?;
    }
    Ok(())
}

/// Simulation instant, integer nanoseconds since the simulation start.
///
/// Ordering, equality and hashing are those of the nanosecond count, so
/// instants can be used directly as ordered map keys.
///
/// ```
/// use sim_core::{SimDuration, SimTime};
///
/// let t = SimTime::from_secs_f64(5.0).unwrap() + SimDuration::from_millis(10);
/// assert_eq!(t.as_nanos(), 5_010_000_000);
/// assert_eq!(t.to_string(), "5.01s");
/// ```
#[derive(
    Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct SimTime(u64);

impl SimTime {
    /// The simulation start.
    pub const ZERO: SimTime = SimTime(0);

    /// The last representable instant (about 584 years after the start).
    pub const MAX: SimTime = SimTime(u64::MAX);

    /// The instant `ns` nanoseconds after the start.
    pub const fn from_nanos(ns: u64) -> Self {
        SimTime(ns)
    }

    /// Nanoseconds since the start.
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// The instant `s` seconds after the start, rounded to the nearest
    /// nanosecond (ties away from zero).
    ///
    /// # Errors
    ///
    /// [`TimeError::NotFinite`] for NaN or infinities,
    /// [`TimeError::Negative`] for values below zero and
    /// [`TimeError::Overflow`] beyond `u64::MAX` nanoseconds.
    pub fn from_secs_f64(s: f64) -> Result<Self, TimeError> {
        secs_f64_to_nanos(s).map(SimTime)
    }

    /// Seconds since the start, computed as `nanos as f64 / 1e9`.
    ///
    /// Exact up to 2^53 ns (about 104 days); beyond that the nearest `f64`.
    #[allow(clippy::cast_precision_loss)]
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / 1e9
    }

    /// `self + d`, or `None` if the result is past [`SimTime::MAX`].
    pub fn checked_add(self, d: SimDuration) -> Option<SimTime> {
        self.0.checked_add(d.0).map(SimTime)
    }

    /// `self - d`, or `None` if the result would be before the start.
    pub fn checked_sub(self, d: SimDuration) -> Option<SimTime> {
        self.0.checked_sub(d.0).map(SimTime)
    }

    /// The span from `earlier` to `self`, or `None` if `earlier > self`.
    pub fn checked_duration_since(self, earlier: SimTime) -> Option<SimDuration> {
        self.0.checked_sub(earlier.0).map(SimDuration)
    }

    /// The span from `earlier` to `self`, or [`SimDuration::ZERO`] if
    /// `earlier > self`.
    pub fn saturating_duration_since(self, earlier: SimTime) -> SimDuration {
        SimDuration(self.0.saturating_sub(earlier.0))
    }
}

impl Add<SimDuration> for SimTime {
    type Output = SimTime;

    /// # Panics
    ///
    /// Panics if the result overflows `u64` nanoseconds, i.e. lies more than
    /// about 584 years after the start. Use [`SimTime::checked_add`] to
    /// handle that case.
    fn add(self, rhs: SimDuration) -> SimTime {
        self.checked_add(rhs)
            .expect("SimTime + SimDuration overflowed u64 nanoseconds (~584 years)")
    }
}

impl AddAssign<SimDuration> for SimTime {
    /// # Panics
    ///
    /// Panics on overflow, as `+` does.
    fn add_assign(&mut self, rhs: SimDuration) {
        *self = *self + rhs;
    }
}

impl Sub<SimTime> for SimTime {
    type Output = SimDuration;

    /// The span from `rhs` to `self`.
    ///
    /// # Panics
    ///
    /// Panics if `rhs > self`. Use [`SimTime::checked_duration_since`] or
    /// [`SimTime::saturating_duration_since`] to handle that case.
    fn sub(self, rhs: SimTime) -> SimDuration {
        self.checked_duration_since(rhs)
            .expect("SimTime - SimTime: the subtracted instant is later")
    }
}

impl fmt::Display for SimTime {
    /// Seconds since the start: exact with trailing zeros trimmed
    /// (`5.01s`), or rounded to the requested precision (`{:.3}` gives
    /// `5.010s`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt_nanos_as_secs(self.0, f)
    }
}

/// Span of simulated time, integer nanoseconds.
///
/// ```
/// use sim_core::SimDuration;
///
/// let beacon = SimDuration::from_millis(100);
/// assert_eq!(beacon * 3, SimDuration::from_millis(300));
/// assert_eq!(SimDuration::from_secs_f64(0.01).unwrap(), SimDuration::from_millis(10));
/// ```
#[derive(
    Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct SimDuration(u64);

impl SimDuration {
    /// The empty span.
    pub const ZERO: SimDuration = SimDuration(0);

    /// The longest representable span (about 584 years).
    pub const MAX: SimDuration = SimDuration(u64::MAX);

    /// A span of `ns` nanoseconds.
    pub const fn from_nanos(ns: u64) -> Self {
        SimDuration(ns)
    }

    /// A span of `us` microseconds.
    ///
    /// # Panics
    ///
    /// Panics if the span overflows `u64` nanoseconds (a compile error in a
    /// `const` context).
    pub const fn from_micros(us: u64) -> Self {
        SimDuration(us * 1_000)
    }

    /// A span of `ms` milliseconds.
    ///
    /// # Panics
    ///
    /// Panics if the span overflows `u64` nanoseconds (a compile error in a
    /// `const` context).
    pub const fn from_millis(ms: u64) -> Self {
        SimDuration(ms * 1_000_000)
    }

    /// A span of `s` seconds.
    ///
    /// # Panics
    ///
    /// Panics if the span overflows `u64` nanoseconds, i.e. `s` is above
    /// about 584 years (a compile error in a `const` context).
    pub const fn from_secs(s: u64) -> Self {
        SimDuration(s * NANOS_PER_SEC)
    }

    /// A span of `s` seconds, rounded to the nearest nanosecond (ties away
    /// from zero).
    ///
    /// # Errors
    ///
    /// [`TimeError::NotFinite`] for NaN or infinities,
    /// [`TimeError::Negative`] for values below zero and
    /// [`TimeError::Overflow`] beyond `u64::MAX` nanoseconds.
    pub fn from_secs_f64(s: f64) -> Result<Self, TimeError> {
        secs_f64_to_nanos(s).map(SimDuration)
    }

    /// The span in nanoseconds.
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// The span in seconds, computed as `nanos as f64 / 1e9`.
    #[allow(clippy::cast_precision_loss)]
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / 1e9
    }

    /// Whether the span is empty.
    pub const fn is_zero(self) -> bool {
        self.0 == 0
    }

    /// `self * k`, or `None` on overflow.
    pub fn checked_mul(self, k: u64) -> Option<SimDuration> {
        self.0.checked_mul(k).map(SimDuration)
    }

    /// `self + rhs`, or `None` on overflow.
    pub fn checked_add(self, rhs: SimDuration) -> Option<SimDuration> {
        self.0.checked_add(rhs.0).map(SimDuration)
    }

    /// `self - rhs`, or `None` if `rhs > self`.
    pub fn checked_sub(self, rhs: SimDuration) -> Option<SimDuration> {
        self.0.checked_sub(rhs.0).map(SimDuration)
    }

    /// `self - rhs`, or [`SimDuration::ZERO`] if `rhs > self`.
    pub fn saturating_sub(self, rhs: SimDuration) -> SimDuration {
        SimDuration(self.0.saturating_sub(rhs.0))
    }
}

impl Add for SimDuration {
    type Output = SimDuration;

    /// # Panics
    ///
    /// Panics on `u64` nanosecond overflow (about 584 years).
    fn add(self, rhs: SimDuration) -> SimDuration {
        self.checked_add(rhs)
            .expect("SimDuration + SimDuration overflowed u64 nanoseconds (~584 years)")
    }
}

impl AddAssign for SimDuration {
    /// # Panics
    ///
    /// Panics on overflow, as `+` does.
    fn add_assign(&mut self, rhs: SimDuration) {
        *self = *self + rhs;
    }
}

impl Sub for SimDuration {
    type Output = SimDuration;

    /// # Panics
    ///
    /// Panics if `rhs > self` (spans are never negative). Use
    /// [`SimDuration::checked_sub`] or [`SimDuration::saturating_sub`] to
    /// handle that case.
    fn sub(self, rhs: SimDuration) -> SimDuration {
        self.checked_sub(rhs)
            .expect("SimDuration - SimDuration underflowed: the subtrahend is longer")
    }
}

impl SubAssign for SimDuration {
    /// # Panics
    ///
    /// Panics on underflow, as `-` does.
    fn sub_assign(&mut self, rhs: SimDuration) {
        *self = *self - rhs;
    }
}

impl Mul<u64> for SimDuration {
    type Output = SimDuration;

    /// # Panics
    ///
    /// Panics on `u64` nanosecond overflow. Use [`SimDuration::checked_mul`]
    /// to handle that case.
    fn mul(self, k: u64) -> SimDuration {
        self.checked_mul(k)
            .expect("SimDuration * u64 overflowed u64 nanoseconds (~584 years)")
    }
}

impl fmt::Display for SimDuration {
    /// The span in seconds: exact with trailing zeros trimmed (`0.1s`), or
    /// rounded to the requested precision (`{:.2}` gives `0.10s`).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt_nanos_as_secs(self.0, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hundredth_of_a_second_is_exact() {
        assert_eq!(SimTime::from_secs_f64(0.01).unwrap().as_nanos(), 10_000_000);
        assert_eq!(
            SimDuration::from_secs_f64(0.01).unwrap().as_nanos(),
            10_000_000
        );
        // Repeated 10 ms steps stay on the grid, unlike f64 accumulation.
        let step = SimDuration::from_secs_f64(0.01).unwrap();
        let mut t = SimTime::ZERO;
        for _ in 0..100 {
            t += step;
        }
        assert_eq!(t, SimTime::from_nanos(1_000_000_000));
    }

    #[test]
    fn rounds_to_nearest_nanosecond() {
        let d = |s: f64| SimDuration::from_secs_f64(s).unwrap().as_nanos();
        assert_eq!(d(1.4e-9), 1);
        assert_eq!(d(1.6e-9), 2);
        assert_eq!(d(0.4e-9), 0);
        assert_eq!(d(2.5e-9), 3, "ties round away from zero");
        assert_eq!(d(0.0), 0);
        assert_eq!(d(-0.0), 0);
        assert_eq!(
            d(1.999_999_999_7),
            2_000_000_000,
            "fraction rounds up a second"
        );
        assert_eq!(d(123_456.789_012_345), 123_456_789_012_345);
        // Far above 2^53 ns the fraction is still converted on its own.
        assert_eq!(d(10_000_000.25), 10_000_000_250_000_000);
    }

    #[test]
    fn rejects_bad_seconds() {
        assert!(matches!(
            SimTime::from_secs_f64(f64::NAN),
            Err(TimeError::NotFinite(v)) if v.is_nan()
        ));
        assert_eq!(
            SimTime::from_secs_f64(f64::INFINITY),
            Err(TimeError::NotFinite(f64::INFINITY))
        );
        assert_eq!(
            SimDuration::from_secs_f64(f64::NEG_INFINITY),
            Err(TimeError::NotFinite(f64::NEG_INFINITY))
        );
        assert_eq!(SimTime::from_secs_f64(-1.0), Err(TimeError::Negative(-1.0)));
        assert_eq!(
            SimDuration::from_secs_f64(-1e-12),
            Err(TimeError::Negative(-1e-12))
        );
        assert_eq!(
            SimTime::from_secs_f64(1e300),
            Err(TimeError::Overflow(1e300))
        );
        // Just above u64::MAX ns (~1.8447e10 s) overflows; just below fits.
        assert_eq!(
            SimDuration::from_secs_f64(1.9e10),
            Err(TimeError::Overflow(1.9e10))
        );
        assert_eq!(
            SimDuration::from_secs_f64(1.8e10).unwrap().as_nanos(),
            18_000_000_000_000_000_000
        );
    }

    #[test]
    fn error_messages_name_the_value() {
        assert!(TimeError::Negative(-1.5).to_string().contains("-1.5"));
        assert!(TimeError::Overflow(1e300).to_string().contains("1e300"));
        assert!(TimeError::NotFinite(f64::NAN).to_string().contains("NaN"));
    }

    #[test]
    fn secs_f64_round_trip() {
        let t = SimTime::from_nanos(5_010_000_000);
        assert_eq!(t.as_secs_f64(), 5.01);
        assert_eq!(SimTime::from_secs_f64(t.as_secs_f64()).unwrap(), t);
        assert_eq!(SimDuration::from_millis(250).as_secs_f64(), 0.25);
    }

    #[test]
    fn constructors_and_arithmetic() {
        assert_eq!(SimDuration::from_secs(2).as_nanos(), 2_000_000_000);
        assert_eq!(SimDuration::from_millis(3).as_nanos(), 3_000_000);
        assert_eq!(SimDuration::from_micros(4).as_nanos(), 4_000);
        assert!(SimDuration::ZERO.is_zero());
        assert!(!SimDuration::from_nanos(1).is_zero());

        let a = SimTime::from_nanos(10);
        let b = SimTime::from_nanos(25);
        assert_eq!(
            b.checked_duration_since(a),
            Some(SimDuration::from_nanos(15))
        );
        assert_eq!(a.checked_duration_since(b), None);
        assert_eq!(a.saturating_duration_since(b), SimDuration::ZERO);
        assert_eq!(b - a, SimDuration::from_nanos(15));
        assert_eq!(SimTime::MAX.checked_add(SimDuration::from_nanos(1)), None);
        assert_eq!(a.checked_sub(SimDuration::from_nanos(11)), None);

        let d = SimDuration::from_nanos(7);
        assert_eq!(d + d, SimDuration::from_nanos(14));
        assert_eq!(d - SimDuration::from_nanos(2), SimDuration::from_nanos(5));
        assert_eq!(d * 3, SimDuration::from_nanos(21));
        assert_eq!(SimDuration::MAX.checked_mul(2), None);
        assert_eq!(
            d.saturating_sub(SimDuration::from_nanos(9)),
            SimDuration::ZERO
        );
    }

    #[test]
    #[should_panic(expected = "underflowed")]
    fn duration_sub_underflow_panics() {
        let _ = SimDuration::from_nanos(1) - SimDuration::from_nanos(2);
    }

    #[test]
    #[should_panic(expected = "overflowed")]
    fn time_add_overflow_panics() {
        let _ = SimTime::MAX + SimDuration::from_nanos(1);
    }

    #[test]
    fn display_in_seconds() {
        assert_eq!(SimTime::from_nanos(5_010_000_000).to_string(), "5.01s");
        assert_eq!(SimTime::ZERO.to_string(), "0s");
        assert_eq!(SimTime::from_nanos(5_000_000_000).to_string(), "5s");
        assert_eq!(SimTime::from_nanos(1).to_string(), "0.000000001s");
        assert_eq!(
            SimTime::from_nanos(123_456_789_012).to_string(),
            "123.456789012s"
        );
        assert_eq!(SimDuration::from_millis(100).to_string(), "0.1s");
        assert_eq!(
            format!("{:.3}", SimTime::from_nanos(5_010_000_000)),
            "5.010s"
        );
        assert_eq!(format!("{:>7}", SimDuration::from_millis(1500)), "   1.5s");
        assert_eq!(format!("{:<6}|", SimDuration::from_secs(2)), "2s    |");
        assert_eq!(format!("{:*^6}", SimDuration::from_secs(2)), "**2s**");
    }

    #[test]
    fn serde_derives_are_present() {
        fn assert_serde<T: Serialize + for<'de> Deserialize<'de>>() {}
        assert_serde::<SimTime>();
        assert_serde::<SimDuration>();
    }
}
