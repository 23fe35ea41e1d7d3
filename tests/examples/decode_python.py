#!/usr/bin/python3
"""The generated Python package of the planepose types (installed by the Debian package)
decodes what the C++ side encodes: every sample of tests/lcm/write_samples.cpp decodes, its
fields are the ones lcm_samples.hpp set, and it encodes back to the same bytes.

    PYTHONPATH=ROOT/usr/lib/python3/dist-packages decode_python.py SAMPLES_DIR TYPE...

Only the standard library is needed to encode and decode; LCM's Python module (not packaged
by Debian) is needed only to publish and subscribe.
"""
import importlib
import os
import sys

K_UTIME = 1609459200123456  # lcm_samples.hpp kUtime


def fail(what):
    print("decode_python: " + what, file=sys.stderr)
    sys.exit(1)


def main():
    if len(sys.argv) < 3:
        print("usage: decode_python.py SAMPLES_DIR TYPE...", file=sys.stderr)
        sys.exit(2)
    samples = sys.argv[1]
    package = importlib.import_module("planepose")
    where = os.path.dirname(package.__file__)
    print("planepose Python package from " + where)
    for name in sys.argv[2:]:
        cls = getattr(package, name, None)
        if cls is None:
            fail("the package has no type " + name)
        with open(os.path.join(samples, name + ".bin"), "rb") as f:
            data = f.read()
        msg = cls.decode(data)
        if msg.utime != K_UTIME:
            fail("%s: utime %d, expected %d" % (name, msg.utime, K_UTIME))
        again = msg.encode()
        if again != data:
            fail("%s: encodes back to %d bytes that differ from the %d decoded"
                 % (name, len(again), len(data)))
        print("%s: %d bytes decoded and encoded back unchanged" % (name, len(data)))
    pose = package.pose_t.decode(open(os.path.join(samples, "pose_t.bin"), "rb").read())
    expected = {
        "seq": 123456789012,
        "status": package.pose_t.DEGRADED,
        "reason": package.pose_t.SINGLE_CENTER,
        "position_mm": [3000.25, 4000.75, 5001.25],
        "orientation": [0.5, -0.5, 0.5, -0.5],
        "spots_used": 15,
        "solver": package.pose_t.ML,
        "time_source": package.pose_t.TIME_LATCH,
        "time_uncertainty_us": 12.5,
    }
    for field, want in expected.items():
        got = getattr(pose, field)
        if (list(got) != want) if isinstance(want, list) else (got != want):
            fail("pose_t.%s is %r, expected %r" % (field, got, want))
    # Boolean arrays decode to lists (LCM 1.3.1's generator made Python 2 lists, which Python 3
    # turns into one-pass iterators; cmake/lcmgen_python_fix.cmake).
    health = package.health_t.decode(open(os.path.join(samples, "health_t.bin"), "rb").read())
    want = [i % 2 == 0 for i in range(8)]  # lcm_samples.hpp make_health
    if health.connected[0] is not True or list(health.connected) != want:
        fail("health_t.connected is %r, expected %r" % (health.connected, want))
    if list(health.clock_state) != [i % 6 for i in range(8)] or health.clock_offset_s[1] != 1234.75:
        fail("health_t clock fields are %r, %r" % (health.clock_state, health.clock_offset_s))
    print("decode_python: all %d types decode; pose_t and health_t fields as encoded"
          % (len(sys.argv) - 2))


if __name__ == "__main__":
    main()
