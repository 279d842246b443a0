within NVAI;
model HIMHASNoAbsorberNondimensional
  "Absorber-free baseline in the scaled form of HIMHASNVAINondimensional: m1 = kHL = 1, time tau = omega_1 t, y = x/x0"
  extends HIMHASNoAbsorber(
    mH = 1, ms = 0, ma = 1/alpha2,
    kHL = 1, ks = kr1, ka = kr3, kH = krnl1,
    cH = 2*zeta1, cs = 2*zeta2, ca = 2*zeta4,
    Fref = F, omegaRef = 1, omega = Omega);
  parameter Real zeta1(unit = "1") = 0.034 "machine-ground damping ratio cH/(2 sqrt(m1 kHL))";
  parameter Real zeta2(unit = "1") = 0.13 "machine-hand damping ratio cs/(2 sqrt(m1 kHL))";
  parameter Real zeta4(unit = "1") = 0.052 "hand-arm damping ratio ca/(2 sqrt(m1 kHL))";
  parameter Real kr1(unit = "1") = 0.21 "stiffness ratio ks/kHL";
  parameter Real kr3(unit = "1") = 0.014 "stiffness ratio ka/kHL";
  parameter Real krnl1(unit = "1") = 3.27e-6 "cubic stiffness ratio kH x0^2/kHL";
  parameter Real alpha2(unit = "1") = 1.12 "mass ratio m1/ma";
  parameter Real F(unit = "1") = 100 "excitation amplitude Fref/(m1 x0 omegaRef^2)";
  parameter Real Omega(unit = "1") = 1.6903 "excitation frequency omega/omega_1";
end HIMHASNoAbsorberNondimensional;
