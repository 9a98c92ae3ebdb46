#!/bin/sh
# Provisions DDS-Security for a site, all with openssl: an identity CA and a
# permissions CA, a certificate and key per node (its subject's CN is the
# node id), a governance document (no unauthenticated participant, join
# access control, discovery, liveliness, metadata and data encrypted) and,
# per node, permissions that let its role publish and subscribe only what
# it must (docs/security.md, "DDS-Security"), each signed by the
# permissions CA (S/MIME).
#
#   deploy/security/provision.sh --site SITE --out DIR [--days N]
#                                [--panoptes BIN] [--node ID:ROLE ...]
#
# Nodes: camera-<id> and tracker-<id> for every enabled camera of the site
# (`panoptes config cameras`), fusion, alarm, console, and `operator` (the
# panoptes tools: read everything, write nothing); --node adds one (roles:
# camera, tracker, fusion, alarm, console, operator). DIR gets
#   identity_ca.pem permissions_ca.pem governance.p7s
#   <node>/cert.pem <node>/key.pem <node>/permissions.p7s
# and the CAs' keys under DIR/private/ (keep them off the nodes' hosts).
# Running it again keeps the CAs and issues the nodes again.
set -eu

site=""
out=""
days=365
panoptes=""
extra=""
while [ $# -gt 0 ]; do
  case "$1" in
    --site) site=$2; shift ;;
    --out) out=$2; shift ;;
    --days) days=$2; shift ;;
    --panoptes) panoptes=$2; shift ;;
    --node) extra="$extra $2"; shift ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "provision.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
[ -n "$site" ] && [ -n "$out" ] || { echo "provision.sh: give --site SITE and --out DIR" >&2; exit 2; }
case "$days" in ''|*[!0-9]*) echo "provision.sh: --days must be a whole number" >&2; exit 2 ;; esac
command -v openssl >/dev/null || { echo "provision.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }
if [ -z "$panoptes" ]; then
  here=$(cd "$(dirname "$0")/../.." && pwd)
  for p in "$here/build/bin/panoptes" "$(command -v panoptes 2>/dev/null || true)"; do
    [ -n "$p" ] && [ -x "$p" ] && { panoptes=$p; break; }
  done
fi
[ -x "$panoptes" ] || { echo "provision.sh: no panoptes binary (build it, or give --panoptes BIN)" >&2; exit 1; }
cameras=$("$panoptes" config cameras "$site") || { echo "provision.sh: cannot read the site $site" >&2; exit 1; }

umask 077
mkdir -p "$out/private"
out=$(cd "$out" && pwd)
log="$out/private/openssl.log"
: > "$log"
ssl() { openssl "$@" >>"$log" 2>&1 || { echo "provision.sh: openssl $1 failed; see $log" >&2; exit 1; }; }

# The two CAs (kept when they exist: nodes issued before stay valid).
for ca in identity permissions; do
  if [ ! -f "$out/${ca}_ca.pem" ]; then
    # digitalSignature: the permissions CA signs the XML documents itself (S/MIME).
    ssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$out/private/${ca}_ca.key" \
      -out "$out/${ca}_ca.pem" -days "$days" -subj "/C=XX/O=Panoptes/CN=Panoptes $ca CA" \
      -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature"
  fi
done

sign() {  # sign XML FILE.xml into FILE.p7s with the permissions CA
  ssl smime -sign -in "$1" -text -out "${1%.xml}.p7s" -signer "$out/permissions_ca.pem" \
    -inkey "$out/private/permissions_ca.key"
}

# Governance: every domain, every topic protected.
cat > "$out/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$out/governance.xml"

# What each role may publish and subscribe (the topics of common/src/bus/topics.cpp).
publishes() {
  case "$1" in
    camera) echo "panoptes/frames panoptes/status" ;;
    tracker) echo "panoptes/tracks2d panoptes/status" ;;
    fusion) echo "panoptes/targets3d panoptes/status" ;;
    alarm) echo "panoptes/alarms panoptes/status" ;;
    console) echo "panoptes/alarm_acks panoptes/status" ;;
    operator) echo "" ;;
    *) echo "provision.sh: unknown role '$1'" >&2; exit 2 ;;
  esac
}
subscribes() {
  case "$1" in
    camera) echo "" ;;
    tracker) echo "panoptes/frames" ;;
    fusion) echo "panoptes/tracks2d" ;;
    alarm) echo "panoptes/targets3d panoptes/status panoptes/frames" ;;
    console|operator) echo "panoptes/frames panoptes/tracks2d panoptes/targets3d panoptes/alarms panoptes/status panoptes/alarm_acks" ;;
  esac
}
topics_xml() {  # TAG TOPICS...
  tag=$1; shift
  [ $# -gt 0 ] || return 0
  printf '          <%s>\n            <topics>\n' "$tag"
  for t in "$@"; do printf '              <topic>%s</topic>\n' "$t"; done
  printf '            </topics>\n            <partitions><partition>*</partition></partitions>\n          </%s>\n' "$tag"
}

not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
issue() {  # NODE ROLE
  node=$1 role=$2
  case "$node" in *[!A-Za-z0-9_.-]*|'') echo "provision.sh: node id '$node' has characters other than A-Z a-z 0-9 _ . -" >&2; exit 2 ;; esac
  dir="$out/$node"
  mkdir -p "$dir"
  ssl req -new -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout "$dir/key.pem" -out "$dir/cert.csr" \
    -subj "/C=XX/O=Panoptes/CN=$node"
  ssl x509 -req -in "$dir/cert.csr" -CA "$out/identity_ca.pem" -CAkey "$out/private/identity_ca.key" \
    -CAserial "$out/private/identity_ca.srl" -CAcreateserial -days "$days" -out "$dir/cert.pem"
  rm -f "$dir/cert.csr"
  {
    printf '<?xml version="1.0" encoding="UTF-8"?>\n<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"\n'
    printf '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">\n'
    printf '  <permissions>\n'
    # One grant per subject form: Cyclone DDS matches "C=XX,O=Panoptes,CN=x",
    # Fast DDS the RFC 2253 order "CN=x,O=Panoptes,C=XX" (docs/dds.md).
    for subject in "C=XX,O=Panoptes,CN=$node" "CN=$node,O=Panoptes,C=XX"; do
      printf '    <grant name="%s">\n      <subject_name>%s</subject_name>\n' "$node ($subject)" "$subject"
      printf '      <validity><not_before>%s</not_before><not_after>%s</not_after></validity>\n' "$not_before" "$not_after"
      printf '      <allow_rule>\n        <domains><id_range><min>0</min><max>230</max></id_range></domains>\n'
      # shellcheck disable=SC2046
      topics_xml publish $(publishes "$role")
      # shellcheck disable=SC2046
      topics_xml subscribe $(subscribes "$role")
      printf '      </allow_rule>\n      <default>DENY</default>\n    </grant>\n'
    done
    printf '  </permissions>\n</dds>\n'
  } > "$dir/permissions.xml"
  sign "$dir/permissions.xml"
  echo "$node ($role): $dir"
}

for cam in $cameras; do
  issue "camera-$cam" camera
  issue "tracker-$cam" tracker
done
issue fusion fusion
issue alarm alarm
issue console console
issue operator operator
for spec in $extra; do issue "${spec%%:*}" "${spec#*:}"; done
chmod 644 "$out"/*.pem "$out"/*.p7s "$out"/*/cert.pem "$out"/*/permissions.p7s
echo "provisioned $(ls -d "$out"/*/ | grep -vc /private/) participants in $out (valid $days days)"
