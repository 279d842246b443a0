within;
package NVAI "The hand-held impact machine, hand-arm system and nonlinear vibration absorber-inerter of Alabi, Gupta & Barry (2023)"
  annotation (Documentation(info = "<html>
<p>Models of a hand-held impact machine coupled to the operator's hand-arm system, with a nonlinear
vibration absorber-inerter: <code>HIMHASNVAI</code> in SI units and
<code>HIMHASNVAINondimensional</code> in the scaled form the analyses use. See
<code>MODEL.md</code> in this folder for the equations, the reading of the printed paper and the
parameter table.</p>
</html>"));
end NVAI;
