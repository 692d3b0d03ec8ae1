//! The feedback modes: how the augmented state `x(k) = [Δz, Δw, Δθ, Δq, z, θ]` is built from
//! what the controller is given (docs/model.md §2, "Feedback modes"): full state, two-sample
//! difference derivatives, the paper's least-squares polynomial filter ([`crate::polynomial`],
//! eq. 37), or a steady-state Kalman filter ([`crate::kalman`]).

/// The feedback modes. In the FMU they are the Enumeration parameter `feedback`, 0–4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Feedback {
    /// The plant's true z, w, θ, q (paper Fig. 3).
    #[default]
    FullState = 0,
    /// Measured z, θ; rates by two-sample difference (paper §IV-A).
    Difference = 1,
    /// The paper's polynomial filter (§V, eq. 37).
    Polynomial = 2,
    /// Steady-state Kalman filter on the augmented model (the paper's future work).
    Kalman = 3,
    /// The Kalman filter fed the polynomial filter's values of depth and pitch instead of the
    /// raw measurements (the paper's §VI: "combined with an observer").
    PolyKalman = 4,
}

impl Feedback {
    /// Whether the augmented state comes from the steady-state observer.
    pub fn uses_observer(self) -> bool {
        matches!(self, Feedback::Kalman | Feedback::PolyKalman)
    }
}

// Read by name (`"polynomial"`) or by the FMU's index (`2`).
fmu_export::choices!(Feedback, what: "feedback mode", type_name: "FeedbackMode", {
    FullState => "full-state", "The true depth, heave velocity, pitch and pitch rate";
    Difference => "difference", "Measured depth and pitch; rates by two-sample differences";
    Polynomial => "polynomial", "The paper's least-squares polynomial filter on the measured depth and pitch";
    Kalman => "kalman", "A steady-state Kalman filter on the augmented model";
    PolyKalman => "poly-kalman", "The Kalman filter fed the polynomial filter's depth and pitch";
});

#[cfg(test)]
mod tests {
    use super::*;
    use fmu_export::Choice;

    #[test]
    fn feedback_names_and_indices_round_trip() {
        for &f in Feedback::ALL {
            assert_eq!(Feedback::from_name(f.name()), Some(f));
            assert_eq!(Feedback::from_index(f as i64), Some(f));
            assert_eq!(f.index(), f as i32);
        }
        assert_eq!(Feedback::from_index(Feedback::ALL.len() as i64), None);
        assert_eq!(Feedback::from_name("observer"), None);
        // Serialised names are the names of `Choice`.
        for &f in Feedback::ALL {
            assert_eq!(serde_json::to_string(&f).unwrap(), format!("\"{}\"", f.name()));
        }
    }
}
