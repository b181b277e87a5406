within SynergisticDesign.Examples;
model ZeroDynamicsOptimum "Zero dynamics and J1 at the 2-parameter optimum (k_b, k_t) = (0.12832292992290736, 0)"
  extends SynergisticDesign.ZeroDynamics(k_b = 0.12832292992290736, k_t = 0);
  extends SynergisticDesign.Icons.Example;
  annotation(experiment(StartTime = 0, StopTime = 0.4579, Interval = 0.004579, Tolerance = 1e-10), Documentation(info = "<html>
<p>The optimum of J1 over p = (k_b, k_t) in [0, 1]^2 (paper Sec. 3.1, docs/case_study.md sec. 7.6): over one period
T_r = 0.4579 s the orbit follows the reference and J1(T_r) = 0.0205149170; Omega = 200.5 s-2 at
the stroke centre.</p>
</html>"));
end ZeroDynamicsOptimum;
