/* What every generated linkage_vars.h (build/mechanisms/<name>/, written by
 * python -m pipeline.mechanisms) includes: the model's variable table types and the generic
 * kernel. The model and the generated tables find it on their include path (-Igeneric). */
#ifndef GENERIC_VARS_H
#define GENERIC_VARS_H

#include <math.h>

#include "../core/model.h"
#include "generic.h"

#define INF HUGE_VAL

#endif
