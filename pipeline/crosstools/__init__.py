"""The other tools' views of the models: the Modelica library compiled and simulated with
rumoca, read with pymoca, and compared with the C FMUs (`modelica`)."""
