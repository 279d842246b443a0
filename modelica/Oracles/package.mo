within;
package Oracles "Small models with known solutions, used as test oracles by pysweep"
  annotation (Documentation(info = "<html>
<p>A damped linear oscillator (analytic solution), a forced Duffing oscillator (harmonic-balance
reference) and the Lorenz system (Lyapunov-exponent reference).</p>
</html>"));
end Oracles;
