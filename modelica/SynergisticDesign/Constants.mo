within SynergisticDesign;
package Constants "Constants of the case study and the thresholds of its domain (those of the C kernel)"
  extends SynergisticDesign.Icons.Package;
  constant Real pi = 3.14159265358979323846 "The constant pi (as Modelica.Constants.pi)";
  constant Real sinMin = 0.02 "A dyad is near its dead point when |sin q2| or |sin q4| < sinMin (MECH_SIN_MIN of the C kernel)";
  constant Integer newtonIterations = 50 "At most this many Newton steps for the equilibrium x0 (as mech_center)";
  constant Real newtonStep(final unit = "m") = 1e-15 "Newton stops after a step |dx| below this";
  constant Real equilibriumRelTol = 1e-12 "Equilibrium accepted when |gamma(x0)| <= equilibriumRelTol |gamma'(x0)| (m) + equilibriumAbsTol";
  constant Real equilibriumAbsTol = 1e-14 "See equilibriumRelTol";
  constant SI.Position chi_centre[2] = {-0.0125, 0.175} "Stroke centre (x_c, r_y) of docs/case_study.md sec. 6.1: both springs are unloaded there by default";
  annotation(Documentation(info = "<html>
<p>The thresholds are the C kernel's (<code>fmus/mechanism/mechanism.h</code>,
<code>mechanism.c</code>, <code>fmus/models/ZeroDynamics/model.c</code>), so that a design the FMUs
reject is rejected here too:</p>
<ul>
<li>the domain N of the minimal form: both dyads reachable and |sin q2|, |sin q4| &ge; sinMin
(a dyad at its dead point makes the Jacobian d th/d chi singular);</li>
<li>on the zero dynamics, alpha keeps the sign it has at the start and |alpha| stays above
ZeroDynamics.alpha_margin_min times its start value, 0 by default (alpha = 0 is g_y = 0: the
input cannot hold y = r_y), and the dyads above ZeroDynamics.dyad_margin_min (&ge; sinMin);</li>
<li>the equilibrium x0 of the zero dynamics: at most newtonIterations Newton steps, stopped
at a step below newtonStep, accepted if |gamma(x0)| &le; equilibriumRelTol |gamma'(x0)| +
equilibriumAbsTol.</li>
</ul>
</html>"));
end Constants;
