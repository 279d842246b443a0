within Oracles;
model Lorenz "Lorenz (1963) system, the classic chaotic oracle: exponents about (0.906, 0, -14.57)"
  parameter Real sigma(unit = "1") = 10 "Prandtl number";
  parameter Real rho(unit = "1") = 28 "Rayleigh number ratio";
  parameter Real beta(unit = "1") = 8/3 "geometric factor";
  Real x(unit = "1", start = 1, fixed = true) "convection rate";
  Real y(unit = "1", start = 1, fixed = true) "horizontal temperature variation";
  Real z(unit = "1", start = 1, fixed = true) "vertical temperature variation";
equation
  der(x) = sigma*(y - x);
  der(y) = x*(rho - z) - y;
  der(z) = x*y - beta*z;
end Lorenz;
