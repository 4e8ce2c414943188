//! Second-order jets: a value with its first and second time derivatives, so a seat displacement
//! written once as a formula of t gives its velocity and acceleration exactly (no numerical
//! differentiation, no drift from integration).

use std::ops::{Add, Mul, Neg, Sub};

/// (f, f′, f″) at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    pub value: f64,
    pub d1: f64,
    pub d2: f64,
}

impl Jet {
    /// The time variable itself: (t, 1, 0).
    pub fn time(t: f64) -> Jet {
        Jet { value: t, d1: 1.0, d2: 0.0 }
    }

    pub fn constant(c: f64) -> Jet {
        Jet { value: c, d1: 0.0, d2: 0.0 }
    }

    /// f(g) for a function with derivatives `f0, f1, f2` at g's value: chain rule to second order.
    fn compose(self, f0: f64, f1: f64, f2: f64) -> Jet {
        Jet { value: f0, d1: f1 * self.d1, d2: f2 * self.d1 * self.d1 + f1 * self.d2 }
    }

    pub fn sin(self) -> Jet {
        let (s, c) = self.value.sin_cos();
        self.compose(s, c, -s)
    }

    pub fn cos(self) -> Jet {
        let (s, c) = self.value.sin_cos();
        self.compose(c, -s, -c)
    }

    pub fn exp(self) -> Jet {
        let e = self.value.exp();
        self.compose(e, e, e)
    }

    pub fn recip(self) -> Jet {
        let r = 1.0 / self.value;
        self.compose(r, -r * r, 2.0 * r * r * r)
    }

    pub fn scale(self, k: f64) -> Jet {
        Jet { value: k * self.value, d1: k * self.d1, d2: k * self.d2 }
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet { value: self.value + o.value, d1: self.d1 + o.d1, d2: self.d2 + o.d2 }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        self + (-o)
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        self.scale(-1.0)
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet {
            value: self.value * o.value,
            d1: self.d1 * o.value + self.value * o.d1,
            d2: self.d2 * o.value + 2.0 * self.d1 * o.d1 + self.value * o.d2,
        }
    }
}

/// A raised-cosine taper: 0 before `start_s`, rising to 1 over `rise_s`, 1 until `end_s − fall_s`,
/// falling to 0 at `end_s` (no fall when `fall_s` is 0). Continuous in value and slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Taper {
    pub start_s: f64,
    pub rise_s: f64,
    pub end_s: f64,
    pub fall_s: f64,
}

impl Taper {
    pub fn at(&self, t: f64) -> Jet {
        let half_cosine = |x: f64, len: f64| -> Jet {
            // 0.5 (1 − cos(π x / len)) for x in [0, len].
            let w = std::f64::consts::PI / len;
            Jet { value: 0.5 * (1.0 - (w * x).cos()), d1: 0.5 * w * (w * x).sin(), d2: 0.5 * w * w * (w * x).cos() }
        };
        if t <= self.start_s {
            Jet::constant(0.0)
        } else if t < self.start_s + self.rise_s {
            half_cosine(t - self.start_s, self.rise_s)
        } else if self.fall_s > 0.0 && t >= self.end_s {
            Jet::constant(0.0)
        } else if self.fall_s > 0.0 && t > self.end_s - self.fall_s {
            let j = half_cosine(self.end_s - t, self.fall_s);
            Jet { value: j.value, d1: -j.d1, d2: j.d2 }
        } else {
            Jet::constant(1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Derivatives of a composite formula against central differences.
    #[test]
    fn derivatives_match_finite_differences() {
        let f = |t: Jet| (t.scale(3.0).sin() * t.exp().recip() + t.cos()) * Jet::constant(2.0);
        let t0 = 0.7;
        let h = 1e-4;
        let v = |t: f64| f(Jet::time(t)).value;
        let j = f(Jet::time(t0));
        assert!((j.d1 - (v(t0 + h) - v(t0 - h)) / (2.0 * h)).abs() < 1e-7);
        assert!((j.d2 - (v(t0 + h) - 2.0 * v(t0) + v(t0 - h)) / (h * h)).abs() < 1e-5);
    }

    #[test]
    fn taper_is_continuous_in_value_and_slope() {
        let taper = Taper { start_s: 1.0, rise_s: 2.0, end_s: 10.0, fall_s: 1.5 };
        for edge in [1.0, 3.0, 8.5, 10.0] {
            let (a, b) = (taper.at(edge - 1e-9), taper.at(edge + 1e-9));
            assert!((a.value - b.value).abs() < 1e-6 && (a.d1 - b.d1).abs() < 1e-6, "at {edge}: {a:?} {b:?}");
        }
    }
}
