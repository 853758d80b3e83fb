//! Unilateral heel/toe contacts, active contact sets and the posture names of Table 3.1.
//!
//! Each foot touches the ground at its heel and its toe. A *posture* is the set of active
//! contact points. Its Table 3.1 name is derived from the set: the phase (`SSP` one foot on the
//! ground, `DSP` both) and per foot `F` (flat: heel and toe), `HO` (heel-off: toe only), `TD`
//! (toe-down: heel only, the toe rotating towards the ground) or `S` (swing). Impacts are named
//! by the posture right after them, with the striking foot marked `HS` (heel strike: the heel
//! lands on a swinging foot), `FS` (foot strike: the second point lands, the foot becomes flat)
//! or `TS` (toe strike: the toe lands on a swinging foot; not in Table 3.1), and the phase `SIP`
//! (single impact: only the striking foot is on the ground afterwards) or `DIP` (double impact).
//! Names always use the *step frame*: `L1` is the leg in stance when the step began.

use crate::models::flat_foot::Leg;
use std::fmt;

/// One of the four contact points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ContactPoint(pub u8);

impl ContactPoint {
    /// Heel of `leg`.
    pub fn heel(leg: Leg) -> Self {
        ContactPoint(2 * leg.index() as u8)
    }
    /// Toe of `leg`.
    pub fn toe(leg: Leg) -> Self {
        ContactPoint(2 * leg.index() as u8 + 1)
    }
    /// All four points: heel 1, toe 1, heel 2, toe 2.
    pub fn all() -> [ContactPoint; 4] {
        [
            ContactPoint(0),
            ContactPoint(1),
            ContactPoint(2),
            ContactPoint(3),
        ]
    }
    /// The leg whose foot carries this point.
    pub fn leg(self) -> Leg {
        if self.0 < 2 {
            Leg::One
        } else {
            Leg::Two
        }
    }
    /// Index 0..4.
    pub fn index(self) -> usize {
        self.0 as usize
    }
    /// `heel1`, `toe1`, `heel2`, `toe2` (physical leg numbers).
    pub fn name(self) -> &'static str {
        ["heel1", "toe1", "heel2", "toe2"][self.index()]
    }
}

/// Contact state of one foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootStatus {
    /// Heel and toe on the ground.
    Flat,
    /// Toe only.
    HeelOff,
    /// Heel only.
    ToeDown,
    /// Off the ground.
    Swing,
}

impl FootStatus {
    fn code(self) -> &'static str {
        match self {
            FootStatus::Flat => "F",
            FootStatus::HeelOff => "HO",
            FootStatus::ToeDown => "TD",
            FootStatus::Swing => "S",
        }
    }
}

/// A set of active contact points (bit i = point i).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct ContactSet(pub u8);

impl ContactSet {
    /// Whether `p` is active.
    pub fn contains(self, p: ContactPoint) -> bool {
        self.0 & (1 << p.0) != 0
    }
    /// The set with `p` added.
    pub fn with(self, p: ContactPoint) -> Self {
        ContactSet(self.0 | (1 << p.0))
    }
    /// The set with `p` removed.
    pub fn without(self, p: ContactPoint) -> Self {
        ContactSet(self.0 & !(1 << p.0))
    }
    /// The union with `other`.
    pub fn with_set(self, other: ContactSet) -> Self {
        ContactSet(self.0 | other.0)
    }
    /// Number of active points.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }
    /// No active point.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Active points in index order.
    pub fn points(self) -> impl Iterator<Item = ContactPoint> {
        ContactPoint::all()
            .into_iter()
            .filter(move |&p| self.contains(p))
    }
    /// Status of `leg`'s foot.
    pub fn foot(self, leg: Leg) -> FootStatus {
        match (
            self.contains(ContactPoint::heel(leg)),
            self.contains(ContactPoint::toe(leg)),
        ) {
            (true, true) => FootStatus::Flat,
            (false, true) => FootStatus::HeelOff,
            (true, false) => FootStatus::ToeDown,
            (false, false) => FootStatus::Swing,
        }
    }
    /// Whether `leg`'s foot touches the ground.
    pub fn touches(self, leg: Leg) -> bool {
        self.foot(leg) != FootStatus::Swing
    }
    /// The swinging leg in single support, if exactly one foot is on the ground.
    pub fn swing_leg(self) -> Option<Leg> {
        match (self.touches(Leg::One), self.touches(Leg::Two)) {
            (true, false) => Some(Leg::Two),
            (false, true) => Some(Leg::One),
            _ => None,
        }
    }
    /// All subsets of `self` that contain `must` (pass `ContactSet(0)` for none), largest first.
    pub fn subsets_containing(self, must: ContactSet) -> Vec<ContactSet> {
        let mut subsets: Vec<ContactSet> = (0u8..16)
            .filter(|&s| s & !self.0 == 0 && s & must.0 == must.0)
            .map(ContactSet)
            .collect();
        subsets.sort_by_key(|s| std::cmp::Reverse(s.len()));
        subsets
    }

    /// Table 3.1 name of this posture; `stance` is the step frame's leg 1.
    pub fn posture_name(self, stance: Leg) -> PostureName {
        let (a, b) = (self.foot(stance), self.foot(stance.other()));
        let phase = match (a != FootStatus::Swing, b != FootStatus::Swing) {
            (true, true) => "DSP",
            (false, false) => "FLIGHT",
            _ => "SSP",
        };
        PostureName(format!("{phase}:L1{}:L2{}", a.code(), b.code()))
    }

    /// Name of the impact in which `striker`'s point landed and after which `self` is the contact
    /// set; `stance` is the step frame's leg 1.
    pub fn impact_name(self, striker: Leg, stance: Leg) -> PostureName {
        let strike = match self.foot(striker) {
            FootStatus::Flat => "FS",
            FootStatus::ToeDown => "HS",
            FootStatus::HeelOff => "TS",
            FootStatus::Swing => "S",
        };
        let other = self.foot(striker.other());
        let phase = if other == FootStatus::Swing {
            "SIP"
        } else {
            "DIP"
        };
        let (l1, l2) = if striker == stance {
            (strike, other.code())
        } else {
            (other.code(), strike)
        };
        PostureName(format!("{phase}:L1{l1}:L2{l2}"))
    }
}

impl fmt::Display for ContactSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.points().map(ContactPoint::name).collect();
        write!(f, "{{{}}}", names.join(", "))
    }
}

/// A posture or impact name such as `SSP:L1F:L2S`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct PostureName(pub String);

impl fmt::Display for PostureName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The twelve postures of Table 3.1, in the table's order.
pub const TABLE_3_1: [&str; 12] = [
    "SSP:L1F:L2S",
    "SSP:L1HO:L2S",
    "SSP:L1S:L2TD",
    "DSP:L1F:L2HO",
    "DSP:L1F:L2TD",
    "DSP:L1HO:L2HO",
    "DSP:L1HO:L2TD",
    "SIP:L1S:L2HS",
    "SIP:L1S:L2FS",
    "DIP:L1F:L2HS",
    "DIP:L1HO:L2HS",
    "DIP:L1HO:L2FS",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_table_3_1() {
        let h1 = ContactPoint::heel(Leg::One);
        let t1 = ContactPoint::toe(Leg::One);
        let h2 = ContactPoint::heel(Leg::Two);
        let t2 = ContactPoint::toe(Leg::Two);
        let s = ContactSet::default().with(h1).with(t1).with(t2);
        assert_eq!(s.posture_name(Leg::One).0, "DSP:L1F:L2HO");
        assert_eq!(s.posture_name(Leg::Two).0, "DSP:L1HO:L2F");
        let ssp = ContactSet::default().with(h1).with(t1);
        assert_eq!(ssp.posture_name(Leg::One).0, "SSP:L1F:L2S");
        assert_eq!(ssp.swing_leg(), Some(Leg::Two));
        let hs = ssp.with(h2);
        assert_eq!(hs.impact_name(Leg::Two, Leg::One).0, "DIP:L1F:L2HS");
        let fs = ContactSet::default().with(t1).with(h2).with(t2);
        assert_eq!(fs.impact_name(Leg::Two, Leg::One).0, "DIP:L1HO:L2FS");
        let sip = ContactSet::default().with(h2).with(t2);
        assert_eq!(sip.impact_name(Leg::Two, Leg::One).0, "SIP:L1S:L2FS");
        assert_eq!(
            ContactSet::default()
                .with(h2)
                .impact_name(Leg::Two, Leg::One)
                .0,
            "SIP:L1S:L2HS"
        );
    }

    #[test]
    fn subsets_are_largest_first_and_keep_the_required_point() {
        let s = ContactSet(0b0111);
        let subs = s.subsets_containing(ContactSet(0b0100));
        assert_eq!(subs.len(), 4);
        assert_eq!(subs[0], s);
        assert!(subs.iter().all(|x| x.0 & 0b0100 != 0));
    }
}
