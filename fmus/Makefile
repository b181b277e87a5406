# Builds every FMU in models/ as FMI 2.0 and FMI 3.0 Co-Simulation (.fmu in $(OUT)/fmi2, $(OUT)/fmi3).
#   make -C fmus                      with CVODE from ../build/sundials (tools/build_sundials.sh)
#   make -C fmus SUNDIALS_DIR=/opt/sundials   with your own SUNDIALS >= 6 (static libraries)
# The shared objects link SUNDIALS statically and export only the fmi2* (fmi3*) symbols.
# Each FMU carries documentation/index.html and documentation/<Name>_ref.csv, the default
# experiment's outputs simulated with fmpy at build time (tools/make_reference.py).

PYTHON ?= ../.venv/bin/python
BUILD ?= ../build
SUNDIALS_DIR ?= $(BUILD)/sundials
OUT ?= $(BUILD)/fmus
MODELS := $(patsubst models/%/model.c,%,$(wildcard models/*/model.c))

FMI_HEADERS := $(shell $(PYTHON) -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
SUNDIALS_LIBS := $(foreach l,cvode arkode nvecserial sunmatrixdense sunlinsoldense sunnonlinsolnewton sunnonlinsolfixedpoint generic,\
  $(firstword $(wildcard $(SUNDIALS_DIR)/lib/libsundials_$(l).a $(SUNDIALS_DIR)/lib64/libsundials_$(l).a)))

CC ?= gcc
CFLAGS ?= -O2
CFLAGS += -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden
CPPFLAGS += -I$(FMI_HEADERS) -I$(SUNDIALS_DIR)/include
LDLIBS := $(SUNDIALS_LIBS) -lm

CORE_SRC := core/instance.c core/stepper.c core/minimize1d.c core/chebyshev.c mechanism/mechanism.c mechanism/mechanism_cs.c models/mechanism_params.c
HEADERS := $(wildcard core/*.h mechanism/*.h models/*.h tests/*.h)
OBJ := $(OUT)/obj

.PHONY: all clean check-sundials
.SECONDARY:
all: check-sundials $(foreach m,$(MODELS),$(OUT)/fmi2/$(m).fmu $(OUT)/fmi3/$(m).fmu) $(OUT)/bin/mechanism_probe $(OUT)/bin/fmu_loop $(OUT)/bin/zd_designs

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

$(OBJ)/%/fmi3.so: $(OBJ)/models/%/model.o $(OBJ)/core/fmi3_glue.o $(CORE_OBJ)
	@mkdir -p $(dir $@)
	$(CC) -shared -Wl,--exclude-libs,ALL -Wl,-z,defs $^ $(LDLIBS) -o $@

# stage<v>/ is the FMU's tree; it is zipped once without the reference result, simulated,
# and zipped again with documentation/<Name>_ref.csv
# $(call package,version,binary folder,model)
define package
	@rm -rf $(OBJ)/$(3)/stage$(1) && mkdir -p $(OBJ)/$(3)/stage$(1)/binaries/$(2) $(OBJ)/$(3)/stage$(1)/documentation $(dir $@)
	cp $(OBJ)/$(3)/fmi$(1).so $(OBJ)/$(3)/stage$(1)/binaries/$(2)/$(3).so
	$(OBJ)/$(3)/describe $(1) > $(OBJ)/$(3)/stage$(1)/modelDescription.xml
	$(PYTHON) ../tools/make_documentation.py models/$(3)/documentation.html $(OBJ)/$(3)/describe $(OBJ)/$(3)/stage$(1)/documentation/index.html
	cd $(OBJ)/$(3)/stage$(1) && rm -f ../noref$(1).fmu && $(abspath $(PYTHON)) -m zipfile -c ../noref$(1).fmu modelDescription.xml binaries documentation
	$(PYTHON) ../tools/make_reference.py $(OBJ)/$(3)/noref$(1).fmu $(OBJ)/$(3)/stage$(1)/documentation/$(3)_ref.csv
	cd $(OBJ)/$(3)/stage$(1) && rm -f $(abspath $@) && $(abspath $(PYTHON)) -m zipfile -c $(abspath $@) modelDescription.xml binaries documentation
endef

$(OUT)/fmi2/%.fmu: $(OBJ)/%/fmi2.so $(OBJ)/%/describe models/%/documentation.html ../tools/make_reference.py
	$(call package,2,linux64,$*)

$(OUT)/fmi3/%.fmu: $(OBJ)/%/fmi3.so $(OBJ)/%/describe models/%/documentation.html ../tools/make_reference.py
	$(call package,3,x86_64-linux,$*)

# test and benchmark helpers: the kernel's numbers as JSON, and the raw C loop over the FMI API
$(OUT)/bin/mechanism_probe: $(OBJ)/tests/mechanism_probe.o $(OBJ)/mechanism/mechanism.o $(OBJ)/mechanism/mechanism_cs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

$(OUT)/bin/fmu_loop: $(OBJ)/tests/fmu_loop.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

$(OUT)/bin/zd_designs: $(OBJ)/tests/zd_designs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

clean:
	rm -rf $(OUT)
