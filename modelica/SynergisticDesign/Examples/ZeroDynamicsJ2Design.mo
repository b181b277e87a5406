within SynergisticDesign.Examples;
model ZeroDynamicsJ2Design "Zero dynamics and J2 at the paper's 4-parameter design (0.116, 0, 0.0183, 0.016)"
  extends SynergisticDesign.ZeroDynamics(k_b = 0.116, k_t = 0, delta_b = 0.0183, delta_t = 0.016);
  extends SynergisticDesign.Icons.Example;
  annotation(experiment(StartTime = 0, StopTime = 0.4579, Interval = 0.004579, Tolerance = 1e-10), Documentation(info = "<html>
<p>The paper's optimum of J2 over p = (k_b, k_t, delta_b, delta_t) (Sec. 3.2): thinner links 3 and
4 (m3 = 0.0392 kg, m4 = 0.105 kg) trade accuracy for mass; J1(T_r) = 0.2554655 and
J2(T_r) = 0.2764435.</p>
</html>"));
end ZeroDynamicsJ2Design;
