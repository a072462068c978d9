model CoupledPendulums "N pendulums hanging from one elastic bar, each driven by its own motor"
  // Each pendulum i (a bob of mass m on a massless rod of length l) is pulled by gravity, damped in
  // its joint, coupled by a torsion spring to the bar's mean angle, and driven by its motor:
  //   m l^2 der(omega[i]) = -m g l sin(phi[i]) - d omega[i] + k (mean(phi) - phi[i]) + tau_max u[i]
  //     + drive sin(2 pi drive_frequency time)
  // The sensors are the angles phi, the motors the commands u in [-1, 1]; the periodic drive (off
  // by default) moves the pendulums from rest without sensor noise.
  parameter Integer N = 2 "number of pendulums";
  parameter Real g(unit = "m/s2") = 9.81 "gravity";
  parameter Real l(unit = "m", min = 0.01) = 0.25 "rod length";
  parameter Real m(unit = "kg", min = 0.001) = 0.1 "bob mass";
  parameter Real d(unit = "N.m.s/rad", min = 0) = 0.01 "joint damping";
  parameter Real k(unit = "N.m/rad", min = 0) = 0.05 "torsion spring to the bar's mean angle";
  parameter Real tau_max(unit = "N.m", min = 0) = 0.2 "motor torque at command 1";
  parameter Real drive(unit = "N.m") = 0 "amplitude of a periodic torque on every pendulum";
  parameter Real drive_frequency(unit = "Hz", min = 0) = 0.5 "frequency of the periodic torque";
  input Real u[N](each min = -1, each max = 1, each start = 0) "motor commands";
  output Real phi[N](each unit = "rad", each start = 0) "angles from the vertical (the sensors)";
  Real omega[N](each unit = "rad/s", each start = 0) "angular velocities";
equation
  for i in 1:N loop
    der(phi[i]) = omega[i];
    der(omega[i]) = (-m * g * l * sin(phi[i]) - d * omega[i] + k * (sum(phi) / N - phi[i])
      + tau_max * u[i] + drive * sin(2 * 3.141592653589793 * drive_frequency * time)) / (m * l ^ 2);
  end for;
end CoupledPendulums;
