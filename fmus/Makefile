# Builds every FMU in models/ as FMI 2.0 Co-Simulation (.fmu in $(OUT)/fmi2).
#   make -C fmus                      with CVODE from ../build/sundials (tools/build_sundials.sh)
#   make -C fmus SUNDIALS_DIR=/opt/sundials   with your own SUNDIALS >= 6 (static libraries)
# The shared objects link SUNDIALS statically and export only the fmi2* symbols.

PYTHON ?= ../.venv/bin/python
BUILD ?= ../build
SUNDIALS_DIR ?= $(BUILD)/sundials
OUT ?= $(BUILD)/fmus
MODELS := $(patsubst models/%/model.c,%,$(wildcard models/*/model.c))

FMI_HEADERS := $(shell $(PYTHON) -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
SUNDIALS_LIBS := $(foreach l,cvode nvecserial sunmatrixdense sunlinsoldense sunnonlinsolnewton generic,\
  $(firstword $(wildcard $(SUNDIALS_DIR)/lib/libsundials_$(l).a $(SUNDIALS_DIR)/lib64/libsundials_$(l).a)))

CC ?= gcc
CFLAGS ?= -O2
CFLAGS += -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden
CPPFLAGS += -I$(FMI_HEADERS) -I$(SUNDIALS_DIR)/include
LDLIBS := $(SUNDIALS_LIBS) -lm

CORE_SRC := core/instance.c mechanism/mechanism.c mechanism/mechanism_cs.c models/mechanism_params.c
HEADERS := $(wildcard core/*.h mechanism/*.h models/*.h)
OBJ := $(OUT)/obj

.PHONY: all clean check-sundials
.SECONDARY:
all: check-sundials $(foreach m,$(MODELS),$(OUT)/fmi2/$(m).fmu) $(OUT)/bin/mechanism_probe $(OUT)/bin/fmu_loop

check-sundials:
	@test -n "$(SUNDIALS_LIBS)" || { echo "no static CVODE in SUNDIALS_DIR=$(SUNDIALS_DIR) (run tools/build_sundials.sh or set SUNDIALS_DIR)"; exit 1; }

$(OBJ)/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(if $(findstring _cs,$<),-fcx-limited-range) -c $< -o $@

CORE_OBJ := $(patsubst %.c,$(OBJ)/%.o,$(CORE_SRC))

# model description and documentation table come from the model's own variable table
$(OBJ)/%/describe: $(OBJ)/models/%/model.o $(OBJ)/core/describe.o $(CORE_OBJ)
	@mkdir -p $(dir $@)
	$(CC) $^ $(LDLIBS) -o $@

$(OBJ)/%/fmi2.so: $(OBJ)/models/%/model.o $(OBJ)/core/fmi2_glue.o $(CORE_OBJ)
	@mkdir -p $(dir $@)
	$(CC) -shared -Wl,--exclude-libs,ALL -Wl,-z,defs $^ $(LDLIBS) -o $@

$(OUT)/fmi2/%.fmu: $(OBJ)/%/fmi2.so $(OBJ)/%/describe models/%/documentation.html
	@rm -rf $(OBJ)/$*/stage2 && mkdir -p $(OBJ)/$*/stage2/binaries/linux64 $(OBJ)/$*/stage2/documentation $(dir $@)
	cp $(OBJ)/$*/fmi2.so $(OBJ)/$*/stage2/binaries/linux64/$*.so
	$(OBJ)/$*/describe 2 > $(OBJ)/$*/stage2/modelDescription.xml
	$(PYTHON) ../tools/make_documentation.py models/$*/documentation.html $(OBJ)/$*/describe $(OBJ)/$*/stage2/documentation/index.html
	cd $(OBJ)/$*/stage2 && rm -f $(abspath $@) && $(abspath $(PYTHON)) -m zipfile -c $(abspath $@) modelDescription.xml binaries documentation

# test and benchmark helpers: the kernel's numbers as JSON, and the raw C loop over the FMI API
$(OUT)/bin/mechanism_probe: $(OBJ)/tests/mechanism_probe.o $(OBJ)/mechanism/mechanism.o $(OBJ)/mechanism/mechanism_cs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

$(OUT)/bin/fmu_loop: $(OBJ)/tests/fmu_loop.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

clean:
	rm -rf $(OUT)
