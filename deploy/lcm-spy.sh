#!/usr/bin/env bash
# Starts lcm-spy with the fleet's wire types on its CLASSPATH, so every QD/* channel is
# decoded field by field (STATUS, HEARTBEAT, REQUEST, WORK/<worker>, RESULT).
#
#   deploy/lcm-spy.sh [URL] [lcm-spy options...]
#   deploy/lcm-spy.sh 'udpm://239.255.76.67:7667?ttl=0'
#
# URL defaults to $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0. The jar is
# built by CMake when a JDK and liblcm-java are installed: $QD_BUILD_DIR/qdwire.jar
# (QD_BUILD_DIR defaults to build/), or give it with QD_WIRE_JAR. lcm-spy needs a display
# (X11; over SSH use ssh -X) and the Debian packages liblcm-java and libjchart2d-java.
set -euo pipefail

usage() {
  cat <<'USAGE'
usage: deploy/lcm-spy.sh [URL] [lcm-spy options...]

Starts lcm-spy with qdwire.jar on its CLASSPATH so that every QD/* channel decodes field
by field. URL defaults to $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0.
Environment: QD_BUILD_DIR (default build/, holds qdwire.jar), QD_WIRE_JAR (the jar
itself), QD_JAVA_DIR (lcm.jar and jchart2d.jar, default /usr/share/java).
Needs a display, a JDK, liblcm-java and libjchart2d-java.
USAGE
}
case "${1:-}" in
  -h|--help) usage; exit 0 ;;
esac

here=$(cd "$(dirname "$0")/.." && pwd)
jar=${QD_WIRE_JAR:-${QD_BUILD_DIR:-$here/build}/qdwire.jar}
if [ ! -f "$jar" ]; then
  echo "$0: $jar not found. Install a JDK and liblcm-java (deploy/install-deps.sh), then rebuild:" >&2
  echo "  cmake -S . -B build && cmake --build build --target qdfleet_wire_jar" >&2
  exit 2
fi

url=${LCM_DEFAULT_URL:-"udpm://239.255.76.67:7667?ttl=0"}
if [ $# -gt 0 ] && [[ "$1" != -* ]]; then
  url=$1
  shift
fi

# lcm-spy finds LCM types by scanning $CLASSPATH for classes with an LCM fingerprint.
java_dir=${QD_JAVA_DIR:-/usr/share/java}
cp="$jar:$java_dir/lcm.jar"
[ -f "$java_dir/jchart2d.jar" ] && cp="$cp:$java_dir/jchart2d.jar"
export CLASSPATH="$cp${CLASSPATH:+:$CLASSPATH}"

# The class is started directly rather than through /usr/bin/lcm-spy: Debian 12's launcher
# passes -Xincgc, which Java 9 and later refuse ("Unrecognized option: -Xincgc").
command -v java >/dev/null || { echo "$0: java not found (install a JRE/JDK)" >&2; exit 2; }
exec java -Djava.net.preferIPv4Stack=true -Xmx256m -cp "$CLASSPATH" lcm.spy.Spy --lcm-url="$url" "$@"
