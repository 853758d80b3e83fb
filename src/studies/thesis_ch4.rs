//! The thesis's Ch. 4 numbers checked against each other (Secs. 4.4.1–4.4.5), and the two
//! readings of its "step" (per step or per stride of two steps).
//!
//! Every printed number is taken as the interval its printed digits allow (`0.44` is
//! `[0.435, 0.445]`; "about 5 kg" is `[4.5, 5.5]`), and each derived number is recomputed from
//! the others by interval arithmetic. A printed value is *consistent* when its own interval meets
//! the recomputed one; the central recomputed value is reported beside it.

use serde::Serialize;

/// A closed interval of positive reals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// A printed value with `decimals` digits after the point: ± half a unit of the last digit.
    pub fn printed(value: f64, decimals: i32) -> Self {
        let h = 0.5 * 10f64.powi(-decimals);
        Interval {
            lo: value - h,
            hi: value + h,
        }
    }
    /// An exact value.
    pub fn exact(value: f64) -> Self {
        Interval {
            lo: value,
            hi: value,
        }
    }
    fn mul(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo * o.lo,
            hi: self.hi * o.hi,
        }
    }
    fn div(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo / o.hi,
            hi: self.hi / o.lo,
        }
    }
    fn add(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo + o.lo,
            hi: self.hi + o.hi,
        }
    }
    fn sqrt(self) -> Interval {
        Interval {
            lo: self.lo.sqrt(),
            hi: self.hi.sqrt(),
        }
    }
    /// Whether two intervals share a point.
    pub fn meets(self, o: Interval) -> bool {
        self.lo <= o.hi && o.lo <= self.hi
    }
    /// Midpoint.
    pub fn mid(self) -> f64 {
        0.5 * (self.lo + self.hi)
    }
}

/// The measured numbers of Secs. 4.1 and 4.4, with the digits the thesis prints.
#[derive(Clone, Debug, Serialize)]
pub struct Measured {
    /// Robot mass "about 5 kg" (Sec. 4.1).
    pub mass_kg: Interval,
    /// Leg length / robot height 0.5 m.
    pub leg_m: Interval,
    /// Average step period 0.90 s.
    pub period_s: Interval,
    /// Average step length 0.44 m.
    pub length_m: Interval,
    /// Walking speed 0.49 m/s.
    pub speed_m_s: Interval,
    /// Froude number 0.22.
    pub froude: Interval,
    /// Electrical motor energy per step 2.35 J (Eq. 4.1 applied to Fig. 4.12).
    pub motor_electrical_j: Interval,
    /// Mechanical motor energy per step 1.35 J (Eq. 4.2).
    pub motor_mechanical_j: Interval,
    /// Motor efficiency 0.88 and gearbox efficiency 0.60 (taken as exact).
    pub efficiencies: [f64; 2],
    /// Mechanical cost of transport 0.063.
    pub cot_mechanical: Interval,
    /// Total cost of transport 0.226.
    pub cot_total: Interval,
    /// Solenoid voltage 12 V, current 1.4 A, on-time 0.15 s (all "about").
    pub solenoid: [Interval; 3],
    /// Solenoid energy 2.52 J.
    pub solenoid_j: Interval,
    /// Gravitational acceleration used for the CoT and the Froude number (9.81, exact).
    pub gravity: f64,
}

impl Default for Measured {
    /// The values printed in Secs. 4.1–4.4.5.
    fn default() -> Self {
        let p = Interval::printed;
        Measured {
            mass_kg: p(5.0, 0),
            leg_m: p(0.5, 1),
            period_s: p(0.90, 2),
            length_m: p(0.44, 2),
            speed_m_s: p(0.49, 2),
            froude: p(0.22, 2),
            motor_electrical_j: p(2.35, 2),
            motor_mechanical_j: p(1.35, 2),
            efficiencies: [0.88, 0.60],
            cot_mechanical: p(0.063, 3),
            cot_total: p(0.226, 3),
            solenoid: [p(12.0, 0), p(1.4, 1), p(0.15, 2)],
            solenoid_j: p(2.52, 2),
            gravity: 9.81,
        }
    }
}

/// One printed number against its recomputation.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    /// What it is.
    pub quantity: &'static str,
    /// How it is recomputed.
    pub relation: &'static str,
    /// The printed value (its interval).
    pub printed: Interval,
    /// The recomputed interval.
    pub recomputed: Interval,
    /// The recomputed value from the printed central values.
    pub central: f64,
    /// Whether they meet.
    pub consistent: bool,
}

impl Measured {
    /// Every interval shrunk to its midpoint (the printed central values).
    fn central(&self) -> Measured {
        let c = |i: Interval| Interval::exact(i.mid());
        Measured {
            mass_kg: c(self.mass_kg),
            leg_m: c(self.leg_m),
            period_s: c(self.period_s),
            length_m: c(self.length_m),
            speed_m_s: c(self.speed_m_s),
            froude: c(self.froude),
            motor_electrical_j: c(self.motor_electrical_j),
            motor_mechanical_j: c(self.motor_mechanical_j),
            efficiencies: self.efficiencies,
            cot_mechanical: c(self.cot_mechanical),
            cot_total: c(self.cot_total),
            solenoid: self.solenoid.map(c),
            solenoid_j: c(self.solenoid_j),
            gravity: self.gravity,
        }
    }
}

/// The thesis's Ch. 4 arithmetic, checked.
pub fn arithmetic(m: &Measured) -> Vec<Check> {
    let central = relations(&m.central());
    relations(m)
        .into_iter()
        .zip(central)
        .map(|(c, mid)| Check {
            central: mid.recomputed.lo,
            ..c
        })
        .collect()
}

fn relations(m: &Measured) -> Vec<Check> {
    let g = Interval::exact(m.gravity);
    let eff = Interval::exact(m.efficiencies[0] * m.efficiencies[1]);
    let weight_distance = m.mass_kg.mul(g).mul(m.length_m);
    let speed = m.length_m.div(m.period_s);
    let check = |quantity, relation, printed: Interval, recomputed: Interval| Check {
        quantity,
        relation,
        printed,
        recomputed,
        central: recomputed.mid(),
        consistent: printed.meets(recomputed),
    };
    vec![
        check(
            "speed [m/s]",
            "step length / step period",
            m.speed_m_s,
            speed,
        ),
        check(
            "Froude number",
            "speed / √(g · leg)",
            m.froude,
            m.speed_m_s.div(g.mul(m.leg_m).sqrt()),
        ),
        check(
            "mechanical motor energy per step [J]",
            "0.88 × 0.60 × electrical energy (Eq. 4.2)",
            m.motor_mechanical_j,
            eff.mul(m.motor_electrical_j),
        ),
        check(
            "mechanical CoT (printed 1.35 J)",
            "mechanical energy / (m g · step length)",
            m.cot_mechanical,
            m.motor_mechanical_j.div(weight_distance),
        ),
        check(
            "mechanical CoT (Eq. 4.2's 0.528 × 2.35 J)",
            "0.528 × electrical energy / (m g · step length)",
            m.cot_mechanical,
            eff.mul(m.motor_electrical_j).div(weight_distance),
        ),
        check(
            "solenoid energy per step [J]",
            "V × I × on-time",
            m.solenoid_j,
            m.solenoid[0].mul(m.solenoid[1]).mul(m.solenoid[2]),
        ),
        check(
            "total CoT",
            "(electrical motor energy + solenoid energy) / (m g · step length)",
            m.cot_total,
            m.motor_electrical_j.add(m.solenoid_j).div(weight_distance),
        ),
    ]
}

/// The measured gait under the two readings of "step".
#[derive(Clone, Debug, Serialize)]
pub struct Reading {
    /// Name of the reading.
    pub name: &'static str,
    /// Period of one step (heel strike to heel strike of the other foot) \[s\].
    pub step_period_s: f64,
    /// Length of one step \[m\].
    pub step_length_m: f64,
    /// Inter-leg angle at heel strike for a leg of the printed length with straight knees and
    /// round feet of 0.05 m (`2 asin(L / 2 / (l − r))` to first order) \[deg\].
    pub interleg_angle_deg: f64,
    /// Share of one step at which a motor burst that starts 0.15 s after heel strike and
    /// settles in 0.2 s is over (Fig. 4.12 says ≈ 40 % of "the gait cycle").
    pub motor_done_share_of_step: f64,
    /// The same as a share of a stride.
    pub motor_done_share_of_stride: f64,
    /// Mechanical CoT if the 1.35 J are per step of this reading.
    pub cot_mechanical: f64,
}

/// Both readings of the printed step length and period.
pub fn readings(m: &Measured) -> Vec<Reading> {
    let (t, l) = (m.period_s.mid(), m.length_m.mid());
    let arc = m.leg_m.mid() - 0.05;
    let done = 0.15 + 0.2;
    let w = m.mass_kg.mid() * m.gravity;
    [
        ("per step", t, l),
        ("per stride (two steps)", t / 2.0, l / 2.0),
    ]
    .into_iter()
    .map(|(name, step_t, step_l)| Reading {
        name,
        step_period_s: step_t,
        step_length_m: step_l,
        interleg_angle_deg: (2.0 * (step_l / 2.0 / arc).asin()).to_degrees(),
        motor_done_share_of_step: done / step_t,
        motor_done_share_of_stride: done / (2.0 * step_t),
        cot_mechanical: m.motor_mechanical_j.mid() / (w * step_l),
    })
    .collect()
}

/// Markdown for the two tables.
pub fn markdown(m: &Measured) -> String {
    let mut s = String::from(
        "| quantity | printed | recomputed as | recomputed | consistent |\n|---|---|---|---|---|\n",
    );
    for c in arithmetic(m) {
        s += &format!(
            "| {} | {} [{:.4}, {:.4}] | {} | {:.4} [{:.4}, {:.4}] | {} |\n",
            c.quantity,
            c.printed.mid(),
            c.printed.lo,
            c.printed.hi,
            c.relation,
            c.central,
            c.recomputed.lo,
            c.recomputed.hi,
            if c.consistent { "yes" } else { "**no**" }
        );
    }
    s += "\n| reading | step period [s] | step length [m] | inter-leg angle at heel strike [deg] | motor burst over at (share of a step) | (share of a stride) | mechanical CoT |\n|---|---|---|---|---|---|---|\n";
    for r in readings(m) {
        s += &format!(
            "| {} | {:.3} | {:.3} | {:.1} | {:.0} % | {:.0} % | {:.4} |\n",
            r.name,
            r.step_period_s,
            r.step_length_m,
            r.interleg_angle_deg,
            100.0 * r.motor_done_share_of_step,
            100.0 * r.motor_done_share_of_stride,
            r.cot_mechanical
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 4.2 with the stated efficiencies gives 1.24 J, not the printed 1.35 J; the other
    /// printed numbers agree with each other to their digits.
    #[test]
    fn only_the_mechanical_energy_is_inconsistent() {
        let checks = arithmetic(&Measured::default());
        let bad: Vec<&str> = checks
            .iter()
            .filter(|c| !c.consistent)
            .map(|c| c.quantity)
            .collect();
        assert_eq!(bad, vec!["mechanical motor energy per step [J]"]);
        let e = &checks[2];
        assert!((e.central - 0.528 * 2.35).abs() < 1e-12);
        assert!((checks[3].central - 1.35 / (5.0 * 9.81 * 0.44)).abs() < 1e-12);
        // Had the thesis printed 1.24 J the check would pass.
        let m = Measured {
            motor_mechanical_j: Interval::printed(1.24, 2),
            ..Measured::default()
        };
        assert!(arithmetic(&m)[2].consistent);
    }

    #[test]
    fn the_stride_reading_halves_step_length_and_period() {
        let r = readings(&Measured::default());
        assert_eq!(r.len(), 2);
        assert!((r[1].step_length_m - 0.22).abs() < 1e-12);
        assert!((r[1].step_period_s - 0.45).abs() < 1e-12);
        // 0.35 s of motor burst is 39 % of a 0.90 s step.
        assert!((r[0].motor_done_share_of_step - 0.35 / 0.9).abs() < 1e-12);
    }
}
