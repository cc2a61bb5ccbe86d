# polydep — one entry point: deps, all, test, verify, bench, run, clean.
#
# Sources are found by wildcard, so a new module is a new file pair and nothing else. The folders are the
# layers (README.md, Layout); each is compiled with only the include paths it may use, so an include
# across a forbidden arrow fails the build:
#   solver/*.c          -> $(B)/libpolydep.a   (physics; -Iinclude only: no HTTP, no JSON, no SQL)
#   core/*.c            -> $(B)/libpdcore.a    (what daemon and CLI share; -Iinclude -Icore)
#   server/*.c          -> $(B)/libpdserver.a  (the daemon; -Iinclude -Icore -Iserver; libmicrohttpd)
#   cli/*.c             -> $(B)/libpdcli.a     (the CLI's commands; -Iinclude -Icore -Icli)
#   server/polydepd.c   -> $(B)/polydepd       (the HTTP daemon)
#   cli/polydep.c       -> $(B)/polydep        (the command-line tool; links no libmicrohttpd)
#   tests/unit/*.c tests/api/*.c + tests/harness.c -> $(B)/run_tests
#   tests/bench/*.c     -> $(B)/bench_*         (one binary each)
# Files under schema/ and server/web/ are compiled into the binaries by schema/embed.sh.
# `make B=build-asan SAN=1` builds the same tree with AddressSanitizer + UBSan.

B        ?= build
CORE_PKGS := libcjson sqlite3 gsl
PKGS     := libmicrohttpd $(CORE_PKGS)
TESTPKGS := libcurl
GIT_REV  := $(shell git rev-parse --short=12 HEAD 2>/dev/null || echo unknown)

CC       ?= cc
OPT      ?= -O2 -g
WARN     := -std=c11 -Wall -Wextra -Wpedantic -Werror
CPPFLAGS := -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE
# The include paths of each layer (see the top of this file); tests and benchmarks see every layer.
INC_solver := -Iinclude
INC_core   := $(INC_solver) -Icore
INC_server := $(INC_core) -Iserver
INC_cli    := $(INC_core) -Icli
INC_tests  := $(INC_core) -Iserver -Icli -Itests
ifeq ($(SAN),1)
OPT      := -O1 -g -fno-omit-frame-pointer
SANFLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined
endif
ifeq ($(SAN),thread)
OPT      := -O1 -g
SANFLAGS := -fsanitize=thread
endif
# libFuzzer (tests/fuzz/, make fuzz): Debian's clang-14, ASan + UBSan, coverage on our code.
ifeq ($(SAN),fuzz)
CC       := clang-14
OPT      := -O1 -g -fno-omit-frame-pointer
SANFLAGS := -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
endif
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) $(TESTPKGS) 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs $(PKGS) 2>/dev/null)
CORE_LIBS  := $(shell pkg-config --libs $(CORE_PKGS) 2>/dev/null) -lpthread -lm
TEST_LIBS  := $(shell pkg-config --libs $(TESTPKGS) 2>/dev/null)
CFLAGS   += $(WARN) $(OPT) $(SANFLAGS) $(PKG_CFLAGS) -MMD -MP
LDFLAGS  += $(SANFLAGS)
LDLIBS   := $(PKG_LIBS) -lpthread -lm

SOLVER_SRC := $(wildcard solver/*.c)
MAINS      := server/polydepd.c cli/polydep.c
CORE_SRC   := $(wildcard core/*.c)
SERVER_SRC := $(filter-out $(MAINS),$(wildcard server/*.c))
CLI_SRC    := $(filter-out $(MAINS),$(wildcard cli/*.c))
TEST_SRC   := tests/harness.c $(wildcard tests/unit/*.c) $(wildcard tests/api/*.c)
BENCH_SRC  := $(wildcard tests/bench/*.c)
EMBED_IN   := $(sort $(wildcard schema/migrations/*.sql) $(wildcard schema/materials/*.json) \
              $(wildcard schema/openapi.*) $(wildcard server/web/*))

obj = $(patsubst %.c,$(B)/obj/%.o,$(1))
SOLVER_OBJ := $(call obj,$(SOLVER_SRC))
CORE_OBJ   := $(call obj,$(CORE_SRC)) $(B)/obj/gen/embedded.o
SERVER_OBJ := $(call obj,$(SERVER_SRC))
CLI_OBJ    := $(call obj,$(CLI_SRC))
TEST_OBJ   := $(call obj,$(TEST_SRC))
BENCH_BIN  := $(patsubst tests/bench/%.c,$(B)/bench_%,$(BENCH_SRC))

.PHONY: all check deps test test-fast verify bench run clean asan format fuzz fuzz-build tsan torture-build soak
all: $(B)/polydepd $(B)/polydep $(B)/run_tests $(BENCH_BIN) $(B)/polydepd_torture
FUZZ_BIN   := $(patsubst tests/fuzz/%.c,build-fuzz/%,$(wildcard tests/fuzz/fuzz_*.c))
FUZZ_SECONDS ?= 60

$(B)/libpolydep.a: $(SOLVER_OBJ)
	@mkdir -p $(@D); rm -f $@; ar rcs $@ $^
$(B)/libpdcore.a: $(CORE_OBJ)
	@mkdir -p $(@D); rm -f $@; ar rcs $@ $^
$(B)/libpdserver.a: $(SERVER_OBJ)
	@mkdir -p $(@D); rm -f $@; ar rcs $@ $^
$(B)/libpdcli.a: $(CLI_OBJ)
	@mkdir -p $(@D); rm -f $@; ar rcs $@ $^
# Archives in the order of the arrows: a layer before the layers it uses.
SERVER_LIBS := $(B)/libpdserver.a $(B)/libpdcore.a $(B)/libpolydep.a
CLI_LIBS    := $(B)/libpdcli.a $(B)/libpdcore.a $(B)/libpolydep.a
ALL_LIBS    := $(B)/libpdserver.a $(B)/libpdcli.a $(B)/libpdcore.a $(B)/libpolydep.a
$(B)/polydepd: $(B)/obj/server/polydepd.o $(SERVER_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
$(B)/polydep: $(B)/obj/cli/polydep.o $(CLI_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) -o $@ $^ $(CORE_LIBS)
$(B)/run_tests: $(TEST_OBJ) $(ALL_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS) $(TEST_LIBS)
$(B)/bench_%: $(B)/obj/tests/bench/%.o $(ALL_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)
# Fuzz targets: tests/fuzz/fuzz_NAME.c -> $(B)/fuzz_NAME (build with B=build-fuzz SAN=fuzz; see fuzz-build).
$(B)/fuzz_%: $(B)/obj/tests/fuzz/fuzz_%.o $(ALL_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) -fsanitize=fuzzer -o $@ $^ $(LDLIBS)
# Allocation-failure build of the daemon (tests/alloc/): malloc, calloc, realloc and strdup wrapped at link
# time so PD_ALLOC_FAIL=N fails the Nth allocation (curl's torture idea); no call site is edited.
TORTURE_WRAP := -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup,--wrap=strndup
$(B)/polydepd_torture: $(B)/obj/server/polydepd.o $(B)/obj/tests/alloc/failmalloc.o $(SERVER_LIBS)
	@echo "  LINK  $@"; $(CC) $(LDFLAGS) $(TORTURE_WRAP) -o $@ $^ $(LDLIBS)

# One rule for every layer, each compiled with its own include paths: INC_<first folder of the source>
# (a folder without an INC_ line gets none and does not compile).
$(B)/obj/%.o: %.c
	@mkdir -p $(@D)
	@echo "  CC    $<"; $(CC) $(INC_$(firstword $(subst /, ,$*))) $(CPPFLAGS) $(CFLAGS) -c -o $@ $<
# The version object carries the git revision; rebuild it whenever the revision changes.
$(B)/obj/core/version.o: CPPFLAGS += -DPD_GIT_REV='"$(GIT_REV)"'
$(B)/obj/core/version.o: $(B)/gen/git_rev.txt
$(B)/gen/git_rev.txt: FORCE
	@mkdir -p $(@D); echo '$(GIT_REV)' | cmp -s - $@ || echo '$(GIT_REV)' > $@
FORCE:
# Keep the objects of the one-file binaries (bench_*, fuzz_*) between builds.
.SECONDARY:

# Embedded files: one C array per file plus a lookup table (schema/embed.sh).
$(B)/gen/embedded.c: schema/embed.sh $(EMBED_IN) Makefile
	@mkdir -p $(@D); sh schema/embed.sh $(EMBED_IN) > $@.tmp && mv $@.tmp $@
$(B)/obj/gen/embedded.o: $(B)/gen/embedded.c
	@mkdir -p $(@D)
	@echo "  CC    $<"; $(CC) $(INC_core) $(CPPFLAGS) $(CFLAGS) -c -o $@ $<

deps:
	@sh tests/deps.sh

asan:
	@$(MAKE) --no-print-directory B=build-asan SAN=1 build-asan/run_tests build-asan/polydepd build-asan/polydep \
	    build-asan/polydepd_torture

# libFuzzer targets in build-fuzz/; `make fuzz` runs each for FUZZ_SECONDS on its corpus.
fuzz-build:
	@$(MAKE) --no-print-directory B=build-fuzz SAN=fuzz $(FUZZ_BIN)
fuzz: fuzz-build
	@sh tests/fuzz/run.sh build-fuzz $(FUZZ_SECONDS) tests/fuzz/corpus

# ThreadSanitizer (build-tsan/): the pool, single-flight and cache unit tests in-process, and the predict API
# tests against build-tsan/polydepd (MHD suspend/resume, workers, timer); a race report ends the daemon
# (halt_on_error) and so fails its test.
TSAN_SUITES ?= race cache api_predict
tsan:
	@$(MAKE) --no-print-directory B=build-tsan SAN=thread build-tsan/run_tests build-tsan/polydepd
	@TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 PD_TEST_SANITIZER=1 build-tsan/run_tests $(TSAN_SUITES)

# The house rules (tests/lint/check.sh): clang-format clean, includes only along the layers' arrows, SQLite
# only in the store, libmicrohttpd only in server/, suites named after their files; then selftest.sh shows
# that each rule, and the test runner's refusal of a filter that matches nothing, can fail.
check: $(B)/run_tests
	@sh tests/lint/check.sh
	@sh tests/lint/selftest.sh $(B)

# The whole suite, normal and sanitizer builds, ending in one `N passed, N failed` line.
test: check all asan fuzz-build
	@sh tests/run_all.sh $(B) build-asan

# Heavy tests, the long crash test, every N of the allocation torture, TSan, and the solver unit tests once
# under valgrind (must be clean).
VALGRIND_SUITES ?= tnm coverage psd impact
verify: all tsan
	@PD_VERIFY=1 $(B)/run_tests impact_verify
	@PD_VERIFY=1 $(B)/run_tests api_crash_random api_alloc_torture
	@valgrind -q --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite \
	    $(B)/run_tests $(VALGRIND_SUITES)

bench: all
	@sh tests/bench/run.sh $(B)

# At least 10 minutes of mixed load; memory and open fds sampled, must stay flat (tests/bench/soak.sh).
SOAK_SECONDS ?= 600
soak: all
	@sh tests/bench/soak.sh $(B) $(SOAK_SECONDS)

# `make run PORT=9090` serves on another port (loopback only; put nginx in front to expose it).
PORT ?= 8080
run: deps all
	@mkdir -p var
	$(B)/polydepd --migrate-only --db var/polydep.db
	$(B)/polydepd --listen 127.0.0.1:$(PORT) --db var/polydep.db

format:
	clang-format -i $(wildcard include/polydep/*.h solver/*.[ch] core/*.[ch] server/*.[ch] cli/*.[ch] \
	    tests/*.[ch] tests/*/*.[ch])

clean:
	rm -rf build build-asan build-tsan build-fuzz

-include $(shell find $(B)/obj -name '*.d' 2>/dev/null)
