// Decodes C++-encoded samples with the classes of planepose_lcmtypes.jar the way lcm-spy does:
// lcm-spy's own type database (lcm.spy.LCMTypeDatabase scans the class path) looks the class up
// by the 8-byte fingerprint at the start of the message, then the class decodes the bytes.
import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.lang.reflect.Field;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;

public class DecodeCheck {
    static final long UTIME = 1609459200123456L;  // lcm_samples.hpp kUtime

    public static void main(String[] args) throws Exception {
        if (args.length < 2) {
            System.err.println("usage: DecodeCheck DIR TYPE...");
            System.exit(2);
        }
        Path dir = Paths.get(args[0]);
        lcm.spy.LCMTypeDatabase spyTypes = new lcm.spy.LCMTypeDatabase();
        for (int i = 1; i < args.length; ++i) {
            String type = args[i];
            byte[] data = Files.readAllBytes(dir.resolve(type + ".bin"));
            long fp = new DataInputStream(new ByteArrayInputStream(data)).readLong();
            Class<?> cls = spyTypes.getClassByFingerprint(fp);
            if (cls == null) fail(type + ": fingerprint " + Long.toHexString(fp) + " unknown to lcm-spy's type database");
            if (!cls.getName().equals("planepose." + type)) fail(type + ": fingerprint maps to " + cls.getName());
            Object msg = cls.getConstructor(byte[].class).newInstance((Object) data);
            Field utime = cls.getField("utime");
            if (utime.getLong(msg) != UTIME) fail(type + ": utime " + utime.getLong(msg) + " != " + UTIME);
            System.out.println(type + ": " + data.length + " bytes decoded, utime " + utime.getLong(msg));
        }
        System.out.println("DecodeCheck: all " + (args.length - 1) + " types decode");
    }

    static void fail(String what) {
        System.err.println("DecodeCheck: " + what);
        System.exit(1);
    }
}
