# What the ZeroDynamics FMU links besides its own model.c and the FMI 2 / FMI 3 glue (paths from fmus/):
# the shared instance and its messages, the stepper over CVODE and ARKODE, the 1-D minimiser, the
# Chebyshev tables, and the five-bar kernel (real and complex-step, its parameters). LINKAGE: the
# kernel's folder (model.c includes its linkage_vars.h).
LINKAGE := mechanism
SOURCES := core/instance.c core/log.c core/stepper.c core/minimize1d.c core/chebyshev.c \
  mechanism/mechanism.c mechanism/mechanism_cs.c mechanism/params.c
