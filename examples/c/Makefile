# In-situ sampler test with isval_check.h:   make test
#
# Variables (override on the command line):
#   ISVAL_INCLUDE  directory holding isval_check.h   (isval gen --harness DIR writes it)
#   GENERATED      directory holding the generated cosine_hemisphere.h (isval gen -o ...);
#                  when it has none, the header is generated into build/ with $(PYTHON).
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
ROOT ?= ../..
ISVAL_INCLUDE ?= $(ROOT)/isval_sym/data
GENERATED ?= $(ROOT)/generated/c
PYTHON ?= python3

ifeq ($(wildcard $(GENERATED)/cosine_hemisphere.h),)
REF_DIR := build/generated/c
REF_HEADER := $(REF_DIR)/cosine_hemisphere.h
else
REF_DIR := $(GENERATED)
REF_HEADER :=
endif

.PHONY: test clean

test: build/check_samplers
	./build/check_samplers

build/check_samplers: check_samplers.c my_samplers.c my_samplers.h $(ISVAL_INCLUDE)/isval_check.h $(REF_HEADER)
	@mkdir -p build
	$(CC) $(CFLAGS) -I$(ISVAL_INCLUDE) -I$(REF_DIR) -o $@ check_samplers.c my_samplers.c -lm

build/generated/c/cosine_hemisphere.h: $(ROOT)/specs/cosine_hemisphere.yaml
	cd $(ROOT) && $(PYTHON) -m isval_sym gen --lang c -o $(CURDIR)/build/generated specs/cosine_hemisphere.yaml

clean:
	rm -rf build
