# What the ZeroDynamics FMU links besides its own model.c and the FMI 2 / FMI 3 glue (paths from fmus/):
# the shared instance, the stepper over CVODE and ARKODE, the 1-D minimiser, the Chebyshev
# tables, the five-bar kernel (real and complex-step) and the mechanism parameters.
SOURCES := core/instance.c core/stepper.c core/minimize1d.c core/chebyshev.c mechanism/mechanism.c \
  mechanism/mechanism_cs.c models/mechanism_params.c
