// Decodes every message of an LCM log file the way lcm-spy does: the type is looked up by
// fingerprint in lcm-spy's own type database (lcm.spy.LCMTypeDatabase, which scans the
// CLASSPATH for LCM types, so qdwire.jar must be on it), decoded with the generated Java
// class, and its public fields are walked by reflection, as lcm-spy's object view does.
// A message counts only when the decode consumes it exactly, or all but a 32-byte HMAC tag.
//
//   java -cp lcm.jar:qdwire.jar:DIR WireDecode LOGFILE
// Prints the first message of every type field by field, then
//   "events N decoded N unknown 0 failed 0 types T" and exits 0 when all decoded.
import java.io.ByteArrayInputStream;
import java.io.DataInput;
import java.io.DataInputStream;
import java.io.EOFException;
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.util.TreeSet;

import lcm.lcm.LCMDataInputStream;
import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class WireDecode {
  static String value(Object v) {
    if (v == null) return "null";
    if (v.getClass().isArray()) {
      int n = Array.getLength(v);
      StringBuilder sb = new StringBuilder("[");
      for (int i = 0; i < Math.min(n, 4); i++) sb.append(i > 0 ? ", " : "").append(value(Array.get(v, i)));
      if (n > 4) sb.append(", ... (" + n + ")");
      return sb.append("]").toString();
    }
    if (v instanceof String) return "\"" + v + "\"";
    return v.toString();
  }

  static String fields(Object msg) throws IllegalAccessException {
    StringBuilder sb = new StringBuilder();
    for (Field f : msg.getClass().getFields()) {
      if (Modifier.isStatic(f.getModifiers())) continue;
      sb.append("  ").append(f.getName()).append(" = ").append(value(f.get(msg))).append("\n");
    }
    return sb.toString();
  }

  public static void main(String[] args) throws Exception {
    if (args.length != 1) {
      System.err.println("usage: WireDecode LOGFILE");
      System.exit(2);
    }
    LCMTypeDatabase types = new LCMTypeDatabase();
    Log log = new Log(args[0], "r");
    long events = 0, decoded = 0, unknown = 0, failed = 0;
    TreeSet<String> seen = new TreeSet<>();
    while (true) {
      Log.Event ev;
      try {
        ev = log.readNext();
      } catch (EOFException e) {
        break;
      }
      events++;
      if (ev.data.length < 8) {
        failed++;
        System.out.println("SHORT " + ev.channel);
        continue;
      }
      long fingerprint = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
      Class<?> cls = types.getClassByFingerprint(fingerprint);
      if (cls == null) {
        unknown++;
        System.out.println("UNKNOWN TYPE on " + ev.channel + String.format(" (fingerprint %016x)", fingerprint));
        continue;
      }
      try {
        LCMDataInputStream in = new LCMDataInputStream(ev.data);
        Object msg = cls.getConstructor(DataInput.class).newInstance(in);
        int left = in.available();
        if (left != 0 && left != 32) throw new IllegalStateException(left + " bytes left over");
        decoded++;
        if (seen.add(cls.getName()))
          System.out.print(ev.channel + " " + cls.getName() + (left == 32 ? " (HMAC tag)" : "") + "\n" + fields(msg));
      } catch (Exception e) {
        failed++;
        Throwable cause = e.getCause() != null ? e.getCause() : e;
        System.out.println("FAILED " + ev.channel + " " + cls.getName() + ": " + cause);
      }
    }
    log.close();
    System.out.println("events " + events + " decoded " + decoded + " unknown " + unknown + " failed " + failed
                       + " types " + seen.size());
    System.exit(events > 0 && decoded == events ? 0 : 1);
  }
}
