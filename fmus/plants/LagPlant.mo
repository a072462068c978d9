model LagPlant "two coupled first-order lags: each joint follows its motor command with time constant tau"
  // The Modelica form of sim/lag_plant.py (without its sensor noise, which is the master's):
  //   der(x) = (M y - x) / tau,   M = [1, coupling; coupling, 1]
  // For constant y: x(t) = M y + (x(0) - M y) exp(-t / tau).
  parameter Real tau(unit = "s", min = 1e-3) = 0.07 "time constant of each lag";
  parameter Real coupling(min = -1, max = 1) = 0.1 "weight of the neighbour's command";
  input Real y1(min = -1, max = 1, start = 0) "motor command of joint 1";
  input Real y2(min = -1, max = 1, start = 0) "motor command of joint 2";
  output Real x1(start = 0) "position of joint 1 (the first sensor)";
  output Real x2(start = 0) "position of joint 2 (the second sensor)";
equation
  der(x1) = (y1 + coupling * y2 - x1) / tau;
  der(x2) = (y2 + coupling * y1 - x2) / tau;
end LagPlant;
