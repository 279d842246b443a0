within Oracles;
model VanDerPol "Van der Pol oscillator, autonomous: at mu = 1 a limit cycle with Lyapunov exponents (0, -1.0599)"
  parameter Real mu(unit = "1") = 1 "nonlinear damping";
  Real x(unit = "1", start = 2, fixed = true) "displacement";
  Real v(unit = "1", start = 0, fixed = true) "velocity";
equation
  der(x) = v;
  der(v) = mu*(1 - x^2)*v - x;
end VanDerPol;
