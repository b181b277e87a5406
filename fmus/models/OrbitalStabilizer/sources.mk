# What the OrbitalStabilizer FMU links besides its own model.c and the FMI 2 / FMI 3 glue (paths from fmus/):
# the shared instance, the stepper over CVODE and ARKODE, the five-bar kernel (real and
# complex-step) and the mechanism parameters.
SOURCES := core/instance.c core/stepper.c mechanism/mechanism.c \
  mechanism/mechanism_cs.c models/mechanism_params.c
