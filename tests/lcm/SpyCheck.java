// lcm-spy's own window, opened in this JVM (lcm.spy.Spy, the class scripts/lcm-spy runs), left
// to listen for SECONDS, then asked what it made of each CHANNEL: the class it decoded the
// channel with, and how many messages it received and failed to decode (its channel table's
// figures, read from the Spy object). Also saves a screenshot of the display to PNG.
//
//   java -cp lcm.jar:jchart2d.jar:planepose_lcmtypes.jar:. SpyCheck URL SECONDS PNG CHANNEL=TYPE...
//
// Exit 0 when every CHANNEL was decoded as planepose.TYPE, with messages and no decode errors.
import java.awt.Frame;
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.Toolkit;
import java.awt.image.BufferedImage;
import java.io.File;
import java.lang.reflect.Field;
import java.util.HashMap;
import javax.imageio.ImageIO;
import javax.swing.SwingUtilities;

public class SpyCheck {
    public static void main(String[] args) throws Exception {
        if (args.length < 4) {
            System.err.println("usage: SpyCheck URL SECONDS PNG CHANNEL=TYPE...");
            System.exit(2);
        }
        lcm.spy.Spy spy = new lcm.spy.Spy(args[0]);
        Thread.sleep((long) (Double.parseDouble(args[1]) * 1000));

        boolean shown = false;
        for (Frame f : Frame.getFrames()) shown = shown || (f.isShowing() && f.getTitle().contains("Spy"));
        if (!shown) fail("no lcm-spy window is showing");

        Field mapField = lcm.spy.Spy.class.getDeclaredField("channelMap");
        mapField.setAccessible(true);
        Field listField = lcm.spy.Spy.class.getDeclaredField("channelList");
        listField.setAccessible(true);
        Object lock = listField.get(spy);  // Spy adds a channel to channelMap under this lock
        boolean ok = true;
        for (int i = 3; i < args.length; ++i) {
            String[] pair = args[i].split("=", 2);
            String channel = pair[0], type = "planepose." + pair[1];
            lcm.spy.ChannelData cd;
            synchronized (lock) {
                @SuppressWarnings("unchecked")
                HashMap<String, lcm.spy.ChannelData> map = (HashMap<String, lcm.spy.ChannelData>) mapField.get(spy);
                cd = map.get(channel);
            }
            if (cd == null) {
                System.out.println(channel + ": not in lcm-spy's table");
                ok = false;
                continue;
            }
            String decoded = cd.cls == null ? "(unknown type)" : cd.cls.getName();
            System.out.println(channel + ": decoded as " + decoded + ", " + cd.nreceived
                               + " received, " + cd.nerrors + " decode errors, "
                               + String.format("%.1f", cd.hz) + " Hz");
            ok = ok && decoded.equals(type) && cd.nreceived > 0 && cd.nerrors == 0;
        }

        Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
        BufferedImage shot = new Robot().createScreenCapture(screen);
        File png = new File(args[2]);
        if (png.getParentFile() != null) png.getParentFile().mkdirs();
        if (!ImageIO.write(shot, "png", png)) fail("cannot write " + png);
        System.out.println("SpyCheck: screenshot " + png + " (" + screen.width + "x" + screen.height + ")");
        System.out.println(ok ? "SpyCheck: every channel decoded" : "SpyCheck: FAILED");
        System.exit(ok ? 0 : 1);
    }

    static void fail(String what) {
        System.err.println("SpyCheck: " + what);
        System.exit(1);
    }
}
