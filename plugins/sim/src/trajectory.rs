//! Open-loop camera trajectories for recordings and benchmarks: the paper's protocol moves the
//! gripper "in a linear trajectory" for depth exploration and "sloshes" it to make objects
//! visible to the event camera. Both are realised as speedl twists, so the arm's kinematics
//! and limits apply as in closed loop.

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trajectory {
    /// No scripted motion (closed loop: commands come in on `sim.cell`'s `commands` input).
    None,
    /// Constant TCP velocity along the base y axis, m/s.
    Linear { speed: f64 },
    /// Side-to-side sinusoid along base y (amplitude m, frequency Hz) with a small yaw swing.
    Slosh { amplitude: f64, frequency: f64 },
    /// A horizontal circle at `speed` (m/s), one turn per `period_s`: the sequencer's
    /// sloshing and servo dither, for recordings of what the pipeline sees.
    Circle { speed: f64, period_s: f64 },
}

impl Trajectory {
    pub fn parse(name: &str, speed: f64) -> Result<Trajectory, String> {
        match name {
            "none" => Ok(Trajectory::None),
            "linear" => Ok(Trajectory::Linear { speed }),
            "slosh" => Ok(Trajectory::Slosh {
                amplitude: 0.03,
                frequency: 1.0,
            }),
            "circle" => Ok(Trajectory::Circle {
                speed,
                period_s: 0.3,
            }),
            other => Err(format!(
                "unknown trajectory '{other}' (known: none, linear, slosh, circle)"
            )),
        }
    }

    /// The base-frame twist to hold at time `t` seconds.
    pub fn twist(&self, t: f64) -> Option<[f64; 6]> {
        use std::f64::consts::TAU;
        match *self {
            Trajectory::None => None,
            Trajectory::Linear { speed } => Some([0.0, speed, 0.0, 0.0, 0.0, 0.0]),
            Trajectory::Slosh {
                amplitude,
                frequency,
            } => {
                let w = TAU * frequency;
                // y = A sin(w t), yaw = 5 deg sin(w t): their derivatives.
                let c = (w * t).cos();
                Some([
                    0.0,
                    amplitude * w * c,
                    0.0,
                    0.0,
                    0.0,
                    5f64.to_radians() * w * c,
                ])
            }
            Trajectory::Circle { speed, period_s } => {
                let w = TAU / period_s;
                Some([
                    speed * (w * t).cos(),
                    speed * (w * t).sin(),
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ])
            }
        }
    }
}
