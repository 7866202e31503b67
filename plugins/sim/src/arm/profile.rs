//! Trapezoidal velocity profile: accelerate at `a` to `v`, cruise, decelerate, as URScript's
//! movej/movel do (triangular when the distance is too short to reach `v`).

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trapezoid {
    pub distance: f64,
    pub speed: f64,
    pub accel: f64,
    /// Time spent accelerating (= decelerating), seconds.
    ramp: f64,
    pub duration: f64,
}

impl Trapezoid {
    /// `distance` >= 0, `speed` > 0, `accel` > 0.
    pub fn new(distance: f64, speed: f64, accel: f64) -> Self {
        let full_ramp = speed / accel;
        let (ramp, speed, duration) = if distance >= speed * full_ramp {
            (full_ramp, speed, full_ramp + distance / speed)
        } else {
            // Never reaches `speed`: peak speed sqrt(d a).
            let peak = (distance * accel).sqrt();
            (peak / accel, peak, 2.0 * peak / accel)
        };
        Trapezoid {
            distance,
            speed,
            accel,
            ramp,
            duration,
        }
    }

    /// Distance covered after `t` seconds.
    pub fn position(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        if self.distance <= 0.0 {
            return 0.0;
        }
        if t < self.ramp {
            0.5 * self.accel * t * t
        } else if t <= self.duration - self.ramp {
            0.5 * self.accel * self.ramp * self.ramp + self.speed * (t - self.ramp)
        } else {
            let left = self.duration - t;
            self.distance - 0.5 * self.accel * left * left
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_the_distance_with_bounded_speed() {
        for (d, v, a) in [(1.0, 0.25, 1.2), (0.01, 0.25, 1.2), (0.0, 1.0, 1.0)] {
            let p = Trapezoid::new(d, v, a);
            assert!((p.position(p.duration) - d).abs() < 1e-12);
            assert_eq!(p.position(0.0), 0.0);
            let dt = 1e-3;
            let mut t = 0.0;
            while t < p.duration {
                let speed = (p.position(t + dt) - p.position(t)) / dt;
                assert!(speed <= v + 1e-9 && speed >= -1e-12, "speed {speed} at {t}");
                t += dt;
            }
        }
        // 1 m at 0.25 m/s with 1.2 m/s^2: 4 s cruise + one ramp of 0.208 s.
        assert!((Trapezoid::new(1.0, 0.25, 1.2).duration - (4.0 + 0.25 / 1.2)).abs() < 1e-12);
    }
}
