within NVAI;
model HIMHASNVAI
  "Hand-held impact machine (H) + hand-arm system (a) + nonlinear vibration absorber-inerter (N), SI units (Alabi, Gupta & Barry 2023)"
  // Masses
  parameter Real mH(unit = "kg") = 1.7 "mass of the hand-held impact machine";
  parameter Real ms(unit = "kg") = 0.049 "mass of the hand skin moving with the machine";
  parameter Real ma(unit = "kg") = 1.55 "mass of the hand-arm system";
  parameter Real mN(unit = "kg") = 0.02*mH "mass of the absorber";
  parameter Real b(unit = "kg") = 0.04*mH "inertance of the inerter between absorber and ground";
  // Machine-ground connection
  parameter Real kHL(unit = "N/m") = 3.0e5 "linear machine-ground stiffness";
  parameter Real kH(unit = "N/m3") = 3.0e8 "cubic machine-ground stiffness (force kH*xH^3)";
  parameter Real cH(unit = "N.s/m") = 50 "machine-ground damping";
  // Machine-hand (skin) connection
  parameter Real ks(unit = "N/m") = 62804 "machine-hand stiffness";
  parameter Real cs(unit = "N.s/m") = 192.90 "machine-hand damping";
  // Hand-arm to trunk (ground)
  parameter Real ka(unit = "N/m") = 4279 "hand-arm to trunk stiffness";
  parameter Real ca(unit = "N.s/m") = 76 "hand-arm to trunk damping";
  // Absorber
  parameter Real kNL(unit = "N/m") = 13280 "linear absorber stiffness";
  parameter Real kN(unit = "N/m3") = 2.5e6 "cubic absorber stiffness (force kN*(xH-xN)^3)";
  parameter Real cN(unit = "N.s/m") = 9.3 "absorber damping";
  // Excitation Fw = Fref*(omega/omegaRef)^2*sin(omega*t)
  parameter Real Fref(unit = "N") = 300 "reference excitation amplitude";
  parameter Real omegaRef(unit = "rad/s") = 164.0 "reference excitation frequency (26.1 Hz)";
  parameter Real omega(unit = "rad/s") = 700.05 "excitation frequency (1.6903 omega_1)";
  // Port: an external force on the machine, for coupling in a co-simulation
  input Real Fext(unit = "N", start = 0) "external force on the machine (input, default 0)";
  // States, named by body; they are outputs too
  output Real xH(unit = "m", displayUnit = "mm", start = 0, fixed = true) "displacement of the machine";
  output Real vH(unit = "m/s", start = 0, fixed = true) "velocity of the machine";
  output Real xa(unit = "m", displayUnit = "mm", start = 0, fixed = true) "displacement of the hand-arm system";
  output Real va(unit = "m/s", start = 0, fixed = true) "velocity of the hand-arm system";
  output Real xN(unit = "m", displayUnit = "mm", start = 0, fixed = true) "displacement of the absorber";
  output Real vN(unit = "m/s", start = 0, fixed = true) "velocity of the absorber";
  // Outputs computed from the states and their derivatives
  output Real aH(unit = "m/s2") "acceleration of the machine";
  output Real aa(unit = "m/s2") "acceleration of the hand-arm system";
  output Real aN(unit = "m/s2") "acceleration of the absorber";
  output Real Fha(unit = "N") "force transmitted from the machine through the skin into the hand-arm system";
equation
  der(xH) = vH;
  der(xa) = va;
  der(xN) = vN;
  // machine (with skin): m1 = mH + ms
  der(vH) = (-cH*vH - kHL*xH - kH*xH^3 - cs*(vH - va) - ks*(xH - xa)
             - cN*(vH - vN) - kNL*(xH - xN) - kN*(xH - xN)^3
             + Fref*(omega/omegaRef)^2*sin(omega*time) + Fext)/(mH + ms);
  // hand-arm system
  der(va) = (-ca*va - ka*xa - cs*(va - vH) - ks*(xa - xH))/ma;
  // absorber with the grounded inerter: m2 = mN + b
  der(vN) = (-cN*(vN - vH) - kNL*(xN - xH) - kN*(xN - xH)^3)/(mN + b);
  aH = der(vH);
  aa = der(va);
  aN = der(vN);
  Fha = cs*(vH - va) + ks*(xH - xa);
  annotation (
    experiment(StartTime = 0, StopTime = 0.25, Tolerance = 1e-8, Interval = 2.5e-5),
    Documentation(info = "<html>
<p>Three bodies on one axis: the hand-held impact machine <b>H</b> (mass mH, with the skin mass ms
moving with it, m1 = mH + ms), the hand-arm system <b>a</b> (ma) and the absorber <b>N</b> (mN)
with a grounded inerter b, so that its effective mass is m2 = mN + b. The machine is held to the
ground by a linear spring kHL, a cubic spring kH and a damper cH, to the hand by the skin (ks, cs);
the hand-arm system is held to the trunk by ka, ca; the absorber is attached to the machine by a
linear spring kNL, a cubic spring kN and a damper cN.</p>
<pre>
m1 xH'' = -cH xH' - kHL xH - kH xH^3 - cs (xH' - xa') - ks (xH - xa)
          - cN (xH' - xN') - kNL (xH - xN) - kN (xH - xN)^3 + Fref (omega/omegaRef)^2 sin(omega t) + Fext
ma xa'' = -ca xa' - ka xa - cs (xa' - xH') - ks (xa - xH)
m2 xN'' = -cN (xN' - xH') - kNL (xN - xH) - kN (xN - xH)^3
</pre>
<p>Ports: the input <code>Fext</code> (N, default 0) is an external force on the machine; the
outputs are the displacements and velocities (the states), the accelerations aH, aa, aN and the
force Fha = cs (xH' - xa') + ks (xH - xa) transmitted through the skin into the hand-arm system.
Parameter values: Table 1 of Alabi, Gupta and Barry, J. Comput. Nonlinear Dynam. 18 (2023).
The reading of the printed equations implemented here is explained in the project's
<code>modelica/NVAI/MODEL.md</code>.</p>
</html>"));
end HIMHASNVAI;
