within NVAI;
model HIMHASNVAINondimensional
  "HIM-HAS-NVAI in the scaled form of the spec: the physical model with m1 = kHL = 1, time tau = omega_1 t, y = x/x0"
  extends HIMHASNVAI(
    mH = 1, ms = 0, ma = 1/alpha2, mN = 1/alpha, b = 0,
    kHL = 1, ks = kr1, kNL = kr2, ka = kr3, kH = krnl1, kN = krnl2,
    cH = 2*zeta1, cs = 2*zeta2, cN = 2*zeta3, ca = 2*zeta4,
    Fref = F, omegaRef = 1, omega = Omega);
  parameter Real zeta1(unit = "1") = 0.034 "machine-ground damping ratio cH/(2 sqrt(m1 kHL))";
  parameter Real zeta2(unit = "1") = 0.13 "machine-hand damping ratio cs/(2 sqrt(m1 kHL))";
  parameter Real zeta3(unit = "1") = 0.0083 "absorber damping ratio cN/(2 sqrt(m1 kHL))";
  parameter Real zeta4(unit = "1") = 0.052 "hand-arm damping ratio ca/(2 sqrt(m1 kHL))";
  parameter Real kr1(unit = "1") = 0.21 "stiffness ratio ks/kHL";
  parameter Real kr2(unit = "1") = 0.052 "stiffness ratio kNL/kHL";
  parameter Real kr3(unit = "1") = 0.014 "stiffness ratio ka/kHL";
  parameter Real krnl1(unit = "1") = 3.27e-6 "cubic stiffness ratio kH x0^2/kHL";
  parameter Real krnl2(unit = "1") = 1.90e-8 "cubic stiffness ratio kN x0^2/kHL";
  parameter Real alpha(unit = "1") = 17.15 "mass ratio m1/(mN + b)";
  parameter Real alpha2(unit = "1") = 1.12 "mass ratio m1/ma";
  parameter Real F(unit = "1") = 100 "excitation amplitude Fref/(m1 x0 omegaRef^2)";
  parameter Real Omega(unit = "1") = 1.6903 "excitation frequency omega/omega_1";
end HIMHASNVAINondimensional;
