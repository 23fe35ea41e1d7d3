// PosePrinter: prints planepose poses from LCM with the Java classes of the planepose package
// (planepose_lcmtypes.jar) and LCM's own jar (Debian: liblcm-java):
//
//   utime_us seq status x_mm y_mm z_mm alpha_deg beta_deg gamma_deg
//
// An INVALID pose carries NaN (never an identity pose); check the status before using the
// numbers. Build and run: see the Makefile next to this file.
//
//   java -cp ... PosePrinter [--url URL] [--count N]
import java.io.IOException;
import lcm.lcm.LCM;
import lcm.lcm.LCMDataInputStream;
import lcm.lcm.LCMSubscriber;
import planepose.pose_t;

public class PosePrinter implements LCMSubscriber {
    private long seen = 0;

    static String statusName(byte s) {
        if (s == pose_t.OK) return "OK";
        if (s == pose_t.DEGRADED) return "DEGRADED";
        return "INVALID";
    }

    @Override
    public synchronized void messageReceived(LCM lcm, String channel, LCMDataInputStream in) {
        try {
            pose_t m = new pose_t(in);
            System.out.printf("%d %d %s %.4f %.4f %.4f %.5f %.5f %.5f%n", m.utime, m.seq,
                              statusName(m.status), m.position_mm[0], m.position_mm[1],
                              m.position_mm[2], m.euler_deg[0], m.euler_deg[1], m.euler_deg[2]);
            ++seen;
            notifyAll();
        } catch (IOException e) {
            System.err.println("PosePrinter: cannot decode a message on " + channel + ": " + e);
        }
    }

    public static void main(String[] args) throws Exception {
        String url = null;
        long count = 0;
        for (int i = 0; i < args.length; ++i) {
            if (args[i].equals("--url") && i + 1 < args.length) {
                url = args[++i];
            } else if (args[i].equals("--count") && i + 1 < args.length) {
                count = Long.parseLong(args[++i]);
            } else {
                System.err.println("usage: PosePrinter [--url URL] [--count N]");
                System.exit(2);
            }
        }
        LCM lcm = url == null ? new LCM() : new LCM(url);
        PosePrinter printer = new PosePrinter();
        System.out.println("# utime_us seq status x_mm y_mm z_mm alpha_deg beta_deg gamma_deg");
        lcm.subscribe("PLANEPOSE_POSE", printer);
        synchronized (printer) {
            while (count == 0 || printer.seen < count) printer.wait();
        }
        lcm.close();
        System.exit(0);
    }
}
