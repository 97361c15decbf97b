# Makefile: the one build file for the renderer, the Ptex library, the tools,
# the tests, the benchmarks and the fuzzers.  Non-recursive; header
# dependencies come from -MMD.  Variants live side by side under build/:
#
#   make            release build: bin/reyes, bin/ptex, libraries, shaders
#   make SAN=1 ...  AddressSanitizer + UndefinedBehaviorSanitizer (build/san)
#   make TSAN=1 ... ThreadSanitizer (build/tsan)
#
# Goals: all render test bench fuzz fuzz-replay clean echo.

.DEFAULT_GOAL := all
SHELL := /bin/sh

ifeq ($(SAN),1)
  VARIANT  := san
  SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
  OPT      := -O1
else ifeq ($(TSAN),1)
  VARIANT  := tsan
  SANFLAGS := -fsanitize=thread
  OPT      := -O1
else
  VARIANT  := rel
  SANFLAGS :=
  OPT      := -O2
endif

B := build/$(VARIANT)
ifeq ($(VARIANT),rel)
  BIN := bin
else
  BIN := $(B)/bin
endif

CC  ?= cc
CXX ?= c++
# Exact float reproduction of the reference Ptex filter needs every product
# rounded on its own: never let the compiler fuse multiply-adds.
FPFLAGS  := -ffp-contract=off
WARN     := -Wall -Wextra -Wshadow -Wpointer-arith -Wmissing-prototypes -Wstrict-prototypes -Wno-unused-parameter
CPPFLAGS := -D_DEFAULT_SOURCE -D_FILE_OFFSET_BITS=64 -Itexture -Ireyes -Ishaders -MMD -MP \
            -DRY_PLUGIN_DIR='"$(CURDIR)/$(B)/lib"' -DRY_SHADER_DIR='"$(CURDIR)/$(B)/shaders"'
CFLAGS   := -std=c11 $(OPT) -g $(FPFLAGS) $(WARN) $(SANFLAGS) -pthread
CXXFLAGS := -std=c++17 $(OPT) -g $(FPFLAGS) -Wall -Wextra $(SANFLAGS) -pthread
LDFLAGS  := $(SANFLAGS) -pthread -rdynamic

# Recursive (=) so these run only when a recipe needs them, after deps.
OIIO_CFLAGS = $(shell pkg-config --cflags OpenImageIO 2>/dev/null)
OIIO_LIBS   = $(shell pkg-config --libs OpenImageIO 2>/dev/null || echo -lOpenImageIO -lOpenImageIO_Util)
OSD_LIBS    := -losdCPU
# OpenEXR's C layer writes .exr without loading OpenImageIO, and libdeflate
# compresses its ZIP chunks (reyes/imgout_exr.c).
EXR_CFLAGS  := -I/usr/include/OpenEXR
SYS_LIBS    := -lOpenEXRCore-3_1 -ldeflate -lz -ldl -lm

# ---------------------------------------------------------------------------
# Sources

PTEX_MAIN  := $(wildcard texture/ptex_tool*.c)
PTEX_SRC   := $(filter-out $(PTEX_MAIN),$(wildcard texture/*.c))
REYES_MAIN := reyes/main.c
REYES_C    := $(filter-out $(REYES_MAIN),$(wildcard reyes/*.c)) $(wildcard shaders/*.c)
REYES_CXX  := reyes/osd_shim.cpp
IMG_SHIM   := reyes/imgout_oiio.cpp
TEST_SRC   := $(wildcard tests/t_*.c) tests/main.c tests/testutil.c tests/json.c
BENCH_SRC  := $(wildcard tests/bench/*.c)
TSAN_SRC   := tests/tsan/tsan_driver.c
FUZZ_SRC   := $(wildcard tests/fuzz/fuzz_*.c)
EXAMPLE_SH := $(wildcard shaders/examples/*.c)

obj = $(patsubst %.c,$(B)/obj/%.o,$(patsubst %.cpp,$(B)/obj/%.o,$(1)))

PTEX_LIB  := $(B)/libptex.a
REYES_LIB := $(B)/libreyes.a
REYES_EXE := $(BIN)/reyes
PTEX_EXE  := $(BIN)/ptex
TEST_EXE  := $(B)/tests/run_tests
SHADER_SO := $(patsubst shaders/examples/%.c,$(B)/shaders/%.so,$(EXAMPLE_SH))
IMG_SO    := $(B)/lib/reyes_oiio.so
BENCH_EXE := $(patsubst tests/bench/%.c,$(B)/bench/%,$(BENCH_SRC))

# (the replay objects too: without their .d files a changed header left
# them stale, and a struct that grew overflowed the stack of an old one)
ALL_OBJ := $(call obj,$(PTEX_SRC) $(PTEX_MAIN) $(REYES_C) $(REYES_CXX) $(REYES_MAIN) $(TEST_SRC) \
                      $(BENCH_SRC) $(TSAN_SRC) $(FUZZ_SRC) tests/fuzz/replay_main.c)
-include $(ALL_OBJ:.o=.d)

# ---------------------------------------------------------------------------
# Goals

.PHONY: all deps deps-fuzz render test bench fuzz fuzz-replay clean echo

all: deps $(PTEX_EXE) $(REYES_EXE) $(IMG_SO) $(SHADER_SO)

deps:
	@sh mk/deps.sh

deps-fuzz:
	@sh mk/deps.sh fuzz

# The default scene's texture is baked from its own mesh, not committed.
RENDER_OUT := scenes/default/default.png
DEFAULT_TEX := scenes/default/cube.ptx
$(DEFAULT_TEX): scenes/default/default.rib $(REYES_EXE)
	$(REYES_EXE) bake -q scenes/default/default.rib --object roundedcube --pattern checker3d \
	  --res 128 --scale 0.5 --color 0.9,0.45,0.15 --color2 0.95,0.85,0.6 -o $@

render: all $(DEFAULT_TEX)
	@$(REYES_EXE) render --progress --stats scenes/default/default.rib
	@echo "render: the image is $(RENDER_OUT)"

# Tests find the binaries and shaders of this variant through the environment.
TEST_ENV := REYES_BIN=$(REYES_EXE) PTEX_BIN=$(PTEX_EXE) REYES_SHADER_DIR=$(B)/shaders \
            REYES_BUILD=$(B) ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
            UBSAN_OPTIONS=print_stacktrace=1
ifeq ($(VARIANT),tsan)
# Criterion cannot start under ThreadSanitizer; a plain driver exercises the
# threaded code instead (tests/tsan/tsan_driver.c).
TSAN_EXE := $(B)/tests/tsan_driver
test: all $(TSAN_EXE) $(IMG_SO)
	@rm -rf $(B)/testtmp && mkdir -p $(B)/testtmp
	@$(TEST_ENV) TSAN_OPTIONS="halt_on_error=1 suppressions=$(CURDIR)/tests/tsan.supp" $(TSAN_EXE) ../shared/ptex-reference/fan5_f32_rgba_mip.ptx \
	  scenes/default/default.rib $(B)/testtmp

$(TSAN_EXE): $(B)/obj/tests/tsan/tsan_driver.o $(REYES_LIB) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ -o $@ $(OSD_LIBS) $(SYS_LIBS)
else
# Each run starts with an empty $(B)/testtmp (the tests' scratch files),
# so they do not pile up from run to run; a failed run's stay to be read.
# A test's process reports a leak (SAN=1) only as it exits, after Criterion
# has counted the test (tests/main.c), so the run fails on any report.
test: all $(TEST_EXE) $(IMG_SO)
	@rm -rf $(B)/testtmp
	@( $(TEST_ENV) $(TEST_EXE) $(TESTFLAGS) 2>&1; echo $$? > $(B)/test.status ) | tee $(B)/test.log
	@if grep -q "ERROR: LeakSanitizer" $(B)/test.log; then \
	  echo "make test: memory was leaked (LeakSanitizer's reports above, in $(B)/test.log)" >&2; \
	  exit 1; fi; exit $$(cat $(B)/test.status)
endif

bench: all $(BENCH_EXE)
	@sh tests/bench/run.sh $(B) $(BIN)

# Coverage-guided fuzzing with clang's libFuzzer (FUZZ_SECONDS each target).
# Each target is built from the sources it needs, instrumented, so a fuzz
# build never depends on the C++ shims.
FUZZ_SECONDS ?= 60
FUZZ_DIR := build/fuzz
FUZZ_EXE := $(patsubst tests/fuzz/%.c,$(FUZZ_DIR)/%,$(FUZZ_SRC))
FUZZ_SRC_fuzz_ptex := $(PTEX_SRC)
FUZZ_SRC_fuzz_rib  := $(wildcard reyes/rib*.c) reyes/ri.c reyes/scene.c reyes/param.c \
                      reyes/log.c reyes/err.c reyes/mathx.c reyes/obj.c reyes/pixfilter.c \
                      reyes/textfile.c reyes/polytri.c
FUZZ_SRC_fuzz_obj  := reyes/obj.c reyes/scene.c reyes/param.c reyes/err.c reyes/mathx.c \
                      reyes/textfile.c
fuzz: deps-fuzz $(FUZZ_EXE)
	@for f in $(FUZZ_EXE); do n=$$(basename $$f); mkdir -p $(FUZZ_DIR)/corpus/$$n; \
	  echo "fuzz: $$n for $(FUZZ_SECONDS) s (new inputs go to $(FUZZ_DIR)/corpus/$$n)"; \
	  $$f -max_total_time=$(FUZZ_SECONDS) -rss_limit_mb=2048 -malloc_limit_mb=512 -timeout=10 \
	    $(FUZZ_DIR)/corpus/$$n \
	    tests/fuzz/corpus/$$n || exit 1; done

.SECONDEXPANSION:
$(FUZZ_DIR)/%: tests/fuzz/%.c $$(FUZZ_SRC_$$*) | deps
	@mkdir -p $(@D)
	clang -std=c11 -O1 -g $(FPFLAGS) -D_DEFAULT_SOURCE -D_FILE_OFFSET_BITS=64 -Itexture -Ireyes \
	  -Ishaders -fsanitize=fuzzer,address,undefined $< $(FUZZ_SRC_$*) -o $@ -lz -lm -pthread

# Replays the committed corpora through the fuzz targets with a plain driver,
# so it works under any variant (CI runs it with SAN=1).
REPLAY_EXE := $(patsubst tests/fuzz/%.c,$(B)/fuzz/%,$(FUZZ_SRC))
fuzz-replay: deps $(REPLAY_EXE)
	@for f in $(REPLAY_EXE); do n=$$(basename $$f); \
	  $(TEST_ENV) $$f tests/fuzz/corpus/$$n/* || exit 1; \
	  echo "fuzz-replay: $$n: $$(ls tests/fuzz/corpus/$$n | wc -l) inputs replayed"; done

clean:
	rm -rf build bin

echo:
	@echo "VARIANT  = $(VARIANT)"
	@echo "CC       = $(CC) $(CPPFLAGS) $(CFLAGS)"
	@echo "CXX      = $(CXX) $(CXXFLAGS) $(OIIO_CFLAGS)"
	@echo "LIBS     = $(OSD_LIBS) $(OIIO_LIBS) $(SYS_LIBS)"

# ---------------------------------------------------------------------------
# Rules

$(B)/obj/%.o: %.c | deps
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(B)/obj/reyes/imgout_exr.o: CPPFLAGS += $(EXR_CFLAGS)

$(B)/obj/%.o: %.cpp | deps
	@mkdir -p $(@D)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $(OIIO_CFLAGS) -c $< -o $@

$(PTEX_LIB): $(call obj,$(PTEX_SRC))
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

$(REYES_LIB): $(call obj,$(REYES_C) $(REYES_CXX))
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

$(PTEX_EXE): $(call obj,$(PTEX_MAIN)) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CC) $(LDFLAGS) $^ -o $@ -lz -lm

$(REYES_EXE): $(call obj,$(REYES_MAIN)) $(REYES_LIB) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ -o $@ $(OSD_LIBS) $(SYS_LIBS)

# The OpenImageIO shim is loaded at run time (see reyes/imgout.h for why).
$(IMG_SO): $(IMG_SHIM) reyes/imgout.h reyes/err.h | deps
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -fPIC -shared -Ireyes $(OIIO_CFLAGS) $< -o $@ $(OIIO_LIBS)

$(TEST_EXE): $(call obj,$(TEST_SRC)) $(REYES_LIB) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ -o $@ -lcriterion $(OSD_LIBS) $(SYS_LIBS)

$(B)/bench/%: $(B)/obj/tests/bench/%.o $(call obj,tests/testutil.c) $(REYES_LIB) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ -o $@ $(OSD_LIBS) $(SYS_LIBS)

# User shaders are shared objects loaded by name; they see only shaders/.
$(B)/shaders/%.so: shaders/examples/%.c | deps
	@mkdir -p $(@D)
	$(CC) -std=c11 $(OPT) -g $(FPFLAGS) $(WARN) -MMD -MP -fPIC -shared -Ishaders -Ireyes -Itexture $< -o $@
-include $(SHADER_SO:.so=.d)

# Objects reached only through the pattern rules above are intermediate to
# make, which would delete them after each run and rebuild them the next.
.SECONDARY:

$(B)/fuzz/%: $(B)/obj/tests/fuzz/%.o $(B)/obj/tests/fuzz/replay_main.o $(REYES_LIB) $(PTEX_LIB)
	@mkdir -p $(@D)
	$(CXX) $(LDFLAGS) $^ -o $@ $(OSD_LIBS) $(SYS_LIBS)
