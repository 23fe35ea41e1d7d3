# A pose printer in C, built against the installed planepose package through pkg-config:
#   make                       (the package installed under /usr or /usr/local)
#   make PKG_CONFIG_PATH=/where/planepose/is/installed/lib/pkgconfig
CC ?= cc
CFLAGS ?= -O2 -Wall -Wextra
PKG_CONFIG ?= pkg-config

pose_printer: pose_printer.c
	$(CC) $(CFLAGS) $(shell $(PKG_CONFIG) --cflags planepose-lcmtypes) -o $@ $< \
	  $(shell $(PKG_CONFIG) --libs planepose-lcmtypes) -lm

clean:
	rm -f pose_printer

.PHONY: clean
