# PosePrinter in Java, built against the installed planepose package:
#   make                                     (the package installed under /usr)
#   make PREFIX=/where/planepose/is/installed
#   make run ARGS="--count 10"
PREFIX ?= /usr
LCM_JAR ?= /usr/share/java/lcm.jar
TYPES_JAR ?= $(PREFIX)/share/java/planepose_lcmtypes.jar
CLASSPATH := $(LCM_JAR):$(TYPES_JAR)

PosePrinter.class: PosePrinter.java
	javac -cp $(CLASSPATH) -d . $<

run: PosePrinter.class
	java -cp $(CLASSPATH):. PosePrinter $(ARGS)

clean:
	rm -f *.class

.PHONY: run clean
