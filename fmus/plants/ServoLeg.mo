model ServoLeg "a hanging two-joint leg (hip, knee) with a position servo in each joint"
  // Point masses m1 at the knee and m2 at the foot, links l1 and l2; q1 is the hip angle from the
  // downward vertical, q2 the knee angle relative to the thigh. Each servo pulls its joint towards
  // the set-point limit * y with torque kp (limit y - q) - kd w. The equations of motion
  //   M(q) der(w) = tau - c(q, w) - G(q)
  //   M11 = (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 cos q2,  M12 = m2 l2^2 + m2 l1 l2 cos q2,  M22 = m2 l2^2
  //   c1 = -m2 l1 l2 sin q2 (2 w1 w2 + w2^2),  c2 = m2 l1 l2 sin q2 w1^2
  //   G1 = (m1 + m2) g l1 sin q1 + m2 g l2 sin(q1 + q2),  G2 = m2 g l2 sin(q1 + q2)
  // are solved for der(w) in closed form (Cramer's rule): b = tau - c - G,
  //   der(w1) = (M22 b1 - M12 b2) / det,  der(w2) = (M11 b2 - M12 b1) / det,  det = M11 M22 - M12^2.
  parameter Real g(unit = "m/s2") = 9.81 "gravity";
  parameter Real m1(unit = "kg", min = 0.001) = 0.1 "mass at the knee";
  parameter Real m2(unit = "kg", min = 0.001) = 0.1 "mass at the foot";
  parameter Real l1(unit = "m", min = 0.01) = 0.1 "thigh length";
  parameter Real l2(unit = "m", min = 0.01) = 0.1 "shank length";
  parameter Real kp(unit = "N.m/rad", min = 0) = 2 "servo stiffness";
  parameter Real kd(unit = "N.m.s/rad", min = 0) = 0.05 "servo damping";
  parameter Real limit(unit = "rad", min = 0) = 0.7853981633974483 "set-point at command 1 (pi/4)";
  input Real y1(min = -1, max = 1, start = 0) "hip command";
  input Real y2(min = -1, max = 1, start = 0) "knee command";
  output Real q1(unit = "rad", start = 0) "hip angle (the first sensor)";
  output Real q2(unit = "rad", start = 0) "knee angle (the second sensor)";
  Real w1(unit = "rad/s", start = 0) "hip angular velocity";
  Real w2(unit = "rad/s", start = 0) "knee angular velocity";
equation
  der(q1) = w1;
  der(q2) = w2;
  der(w1) = ((m2 * l2 ^ 2) * (kp * (limit * y1 - q1) - kd * w1
      + m2 * l1 * l2 * sin(q2) * (2 * w1 * w2 + w2 ^ 2)
      - (m1 + m2) * g * l1 * sin(q1) - m2 * g * l2 * sin(q1 + q2))
    - (m2 * l2 ^ 2 + m2 * l1 * l2 * cos(q2)) * (kp * (limit * y2 - q2) - kd * w2
      - m2 * l1 * l2 * sin(q2) * w1 ^ 2 - m2 * g * l2 * sin(q1 + q2)))
    / (((m1 + m2) * l1 ^ 2 + m2 * l2 ^ 2 + 2 * m2 * l1 * l2 * cos(q2)) * (m2 * l2 ^ 2)
      - (m2 * l2 ^ 2 + m2 * l1 * l2 * cos(q2)) ^ 2);
  der(w2) = (((m1 + m2) * l1 ^ 2 + m2 * l2 ^ 2 + 2 * m2 * l1 * l2 * cos(q2)) * (kp * (limit * y2 - q2) - kd * w2
      - m2 * l1 * l2 * sin(q2) * w1 ^ 2 - m2 * g * l2 * sin(q1 + q2))
    - (m2 * l2 ^ 2 + m2 * l1 * l2 * cos(q2)) * (kp * (limit * y1 - q1) - kd * w1
      + m2 * l1 * l2 * sin(q2) * (2 * w1 * w2 + w2 ^ 2)
      - (m1 + m2) * g * l1 * sin(q1) - m2 * g * l2 * sin(q1 + q2)))
    / (((m1 + m2) * l1 ^ 2 + m2 * l2 ^ 2 + 2 * m2 * l1 * l2 * cos(q2)) * (m2 * l2 ^ 2)
      - (m2 * l2 ^ 2 + m2 * l1 * l2 * cos(q2)) ^ 2);
end ServoLeg;
