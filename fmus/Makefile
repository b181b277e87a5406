# Builds every FMU in models/ as FMI 2.0 and FMI 3.0 Co-Simulation (.fmu in $(OUT)/fmi2, $(OUT)/fmi3),
# each archive with a Linux and a 64-bit Windows binary:
#   make -C fmus                      with SUNDIALS from ../build/sundials and ../build/sundials-win64
#                                     (tools/build_sundials.sh PREFIX linux|win64)
#   make -C fmus WINDOWS=0            Linux only (no mingw-w64 needed)
#   make -C fmus SUNDIALS_DIR=/opt/sundials   with your own SUNDIALS >= 6 (static CVODE and ARKODE)
# The shared objects and DLLs link SUNDIALS statically and export only the fmi2* (fmi3*)
# functions; the DLLs (Debian's mingw-w64, the same C flags) also link libgcc statically and
# import only Windows system DLLs (KERNEL32, msvcrt).
# Each model lists what it links in models/<Name>/sources.mk (SOURCES := ..., paths from here),
# besides its own model.c and the FMI glue.
# Each FMU carries documentation/index.html and documentation/<Name>_ref.csv, the default
# experiment's outputs simulated with fmpy at build time (tools/make_reference.py).

PYTHON ?= ../.venv/bin/python
BUILD ?= ../build
SUNDIALS_DIR ?= $(BUILD)/sundials
SUNDIALS_WIN64_DIR ?= $(BUILD)/sundials-win64
OUT ?= $(BUILD)/fmus
WINDOWS ?= 1
MODELS := $(patsubst models/%/model.c,%,$(wildcard models/*/model.c))
WIN64 := $(filter 1 yes true,$(WINDOWS))

# the FMI 2.0 / 3.0 headers of the standard, vendored (include/README.md)
FMI_HEADERS := include
SUNDIALS_COMPONENTS := cvode arkode nvecserial sunmatrixdense sunlinsoldense sunnonlinsolnewton generic
sundials_libs = $(foreach l,$(SUNDIALS_COMPONENTS),\
  $(firstword $(wildcard $(1)/lib/libsundials_$(l).a $(1)/lib64/libsundials_$(l).a)))
SUNDIALS_LIBS := $(call sundials_libs,$(SUNDIALS_DIR))

CC ?= gcc
CFLAGS ?= -O2
CFLAGS += -std=c11 -Wall -Wextra -Werror -fPIC -fvisibility=hidden
CPPFLAGS += -I$(FMI_HEADERS) -I$(SUNDIALS_DIR)/include
LDLIBS := $(SUNDIALS_LIBS) -lm

# Windows: the same C flags; -static links libgcc (and any other runtime library) into the
# DLL, -s drops the debug sections of mingw's static runtime; no timestamp and a fixed
# preferred image base (not one hashed from the output path) make the DLL reproducible.
WIN64_CC ?= x86_64-w64-mingw32-gcc
WIN64_SUNDIALS_LIBS := $(call sundials_libs,$(SUNDIALS_WIN64_DIR))
WIN64_CPPFLAGS := -I$(FMI_HEADERS) -I$(SUNDIALS_WIN64_DIR)/include
WIN64_LDFLAGS := -shared -static -s -Wl,--exclude-libs,ALL -Wl,--no-insert-timestamp -Wl,--disable-auto-image-base
WIN64_LDLIBS := $(WIN64_SUNDIALS_LIBS) -lm

HEADERS := $(wildcard core/*.h mechanism/*.h models/*.h tests/*.h $(FMI_HEADERS)/*.h)
OBJ := $(OUT)/obj
WOBJ := $(OUT)/obj-win64

# models/<Name>/sources.mk sets SOURCES; SOURCES.<Name> keeps it
define read_sources
SOURCES :=
$$(if $$(wildcard models/$(1)/sources.mk),,$$(error models/$(1)/sources.mk is missing: list what $(1) links, e.g. SOURCES := core/instance.c))
include models/$(1)/sources.mk
SOURCES.$(1) := $$(SOURCES)
endef
$(foreach m,$(MODELS),$(eval $(call read_sources,$(m))))
objects = $(patsubst %.c,$(1)/%.o,$(2))

# the platforms in the archives; a change of WINDOWS repackages every FMU
PLATFORMS := linux $(if $(WIN64),win64)
PLATFORMS_STAMP := $(OBJ)/platforms
$(shell mkdir -p $(OBJ) && (echo "$(PLATFORMS)" | cmp -s - $(PLATFORMS_STAMP) || echo "$(PLATFORMS)" > $(PLATFORMS_STAMP)))

.PHONY: all clean check-sundials check-win64
.SECONDARY:
all: check-sundials $(if $(WIN64),check-win64) \
  $(foreach m,$(MODELS),$(OUT)/fmi2/$(m).fmu $(OUT)/fmi3/$(m).fmu) \
  $(OUT)/bin/mechanism_probe $(OUT)/bin/fmu_loop $(OUT)/bin/fmi_run $(if $(WIN64),$(OUT)/bin/fmi_run.exe)

check-sundials:
	@test -n "$(filter %cvode.a,$(SUNDIALS_LIBS))" -a -n "$(filter %arkode.a,$(SUNDIALS_LIBS))" || { echo "no static CVODE and ARKODE in SUNDIALS_DIR=$(SUNDIALS_DIR) (run tools/build_sundials.sh or set SUNDIALS_DIR)"; exit 1; }

check-win64:
	@command -v $(WIN64_CC) >/dev/null || { echo "$(WIN64_CC) not found: the FMUs carry a Windows binary by default. Install gcc-mingw-w64-x86-64 (make setup does), or build Linux only with WINDOWS=0"; exit 1; }
	@test -n "$(filter %cvode.a,$(WIN64_SUNDIALS_LIBS))" -a -n "$(filter %arkode.a,$(WIN64_SUNDIALS_LIBS))" || { echo "no static Windows CVODE and ARKODE in SUNDIALS_WIN64_DIR=$(SUNDIALS_WIN64_DIR) (run tools/build_sundials.sh PREFIX win64, or build Linux only with WINDOWS=0)"; exit 1; }

$(OBJ)/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(if $(findstring _cs,$<),-fcx-limited-range) -c $< -o $@

$(WOBJ)/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(WIN64_CC) $(WIN64_CPPFLAGS) $(CFLAGS) $(if $(findstring _cs,$<),-fcx-limited-range) -c $< -o $@

# $(call model_rules,Name): the model description writer, the shared objects and the DLLs
define model_rules
# model description and documentation table come from the model's own variable table
$(OBJ)/$(1)/describe: $(call objects,$(OBJ),models/$(1)/model.c core/describe.c $(SOURCES.$(1))) $(SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(CC) $$(filter %.o,$$^) $$(LDLIBS) -o $$@

$(OBJ)/$(1)/fmi%.so: $(call objects,$(OBJ),models/$(1)/model.c core/fmi%_glue.c $(SOURCES.$(1))) $(SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(CC) -shared -Wl,--exclude-libs,ALL -Wl,-z,defs $$(filter %.o,$$^) $$(LDLIBS) -o $$@

$(WOBJ)/$(1)/fmi%.dll: $(call objects,$(WOBJ),models/$(1)/model.c core/fmi%_glue.c $(SOURCES.$(1))) $(WIN64_SUNDIALS_LIBS)
	@mkdir -p $$(dir $$@)
	$$(WIN64_CC) $$(WIN64_LDFLAGS) $$(filter %.o,$$^) $$(WIN64_LDLIBS) -o $$@
endef
$(foreach m,$(MODELS),$(eval $(call model_rules,$(m))))

# stage<v>/ is the FMU's tree; it is zipped once without the reference result, simulated,
# and zipped again with documentation/<Name>_ref.csv
# $(call package,version,Linux binary folder,Windows binary folder,model)
define package
	@rm -rf $(OBJ)/$(4)/stage$(1) && mkdir -p $(OBJ)/$(4)/stage$(1)/binaries/$(2) $(OBJ)/$(4)/stage$(1)/documentation $(dir $@)
	cp $(OBJ)/$(4)/fmi$(1).so $(OBJ)/$(4)/stage$(1)/binaries/$(2)/$(4).so
	$(if $(WIN64),mkdir -p $(OBJ)/$(4)/stage$(1)/binaries/$(3) && cp $(WOBJ)/$(4)/fmi$(1).dll $(OBJ)/$(4)/stage$(1)/binaries/$(3)/$(4).dll)
	$(OBJ)/$(4)/describe $(1) > $(OBJ)/$(4)/stage$(1)/modelDescription.xml
	$(PYTHON) ../tools/make_documentation.py models/$(4)/documentation.html $(OBJ)/$(4)/describe $(OBJ)/$(4)/stage$(1)/documentation/index.html
	cd $(OBJ)/$(4)/stage$(1) && rm -f ../noref$(1).fmu && $(abspath $(PYTHON)) -m zipfile -c ../noref$(1).fmu modelDescription.xml binaries documentation
	$(PYTHON) ../tools/make_reference.py $(OBJ)/$(4)/noref$(1).fmu $(OBJ)/$(4)/stage$(1)/documentation/$(4)_ref.csv
	cd $(OBJ)/$(4)/stage$(1) && rm -f $(abspath $@) && $(abspath $(PYTHON)) -m zipfile -c $(abspath $@) modelDescription.xml binaries documentation
endef

PACKAGE_DEPS = $(OBJ)/%/describe models/%/documentation.html ../tools/make_reference.py ../tools/make_documentation.py $(PLATFORMS_STAMP)

$(OUT)/fmi2/%.fmu: $(OBJ)/%/fmi2.so $(if $(WIN64),$(WOBJ)/%/fmi2.dll) $(PACKAGE_DEPS)
	$(call package,2,linux64,win64,$*)

$(OUT)/fmi3/%.fmu: $(OBJ)/%/fmi3.so $(if $(WIN64),$(WOBJ)/%/fmi3.dll) $(PACKAGE_DEPS)
	$(call package,3,x86_64-linux,x86_64-windows,$*)

# test and benchmark helpers: the kernel's numbers as JSON, the raw C loop over the FMI API,
# and the FMI 2/3 driver of the cross-platform check, for Linux and for Windows (under Wine)
$(OUT)/bin/mechanism_probe: $(OBJ)/tests/mechanism_probe.o $(OBJ)/mechanism/mechanism.o $(OBJ)/mechanism/mechanism_cs.o
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@

$(OUT)/bin/fmu_loop: $(OBJ)/tests/fmu_loop.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -o $@

$(OUT)/bin/fmi_run: $(OBJ)/tests/fmi_run.o
	@mkdir -p $(dir $@)
	$(CC) $^ -ldl -lm -o $@

$(OUT)/bin/fmi_run.exe: $(WOBJ)/tests/fmi_run.o
	@mkdir -p $(dir $@)
	$(WIN64_CC) -static -s -Wl,--no-insert-timestamp $^ -lm -o $@

clean:
	rm -rf $(OUT)
