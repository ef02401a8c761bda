#!/usr/bin/env bash
# Creates the DDS-Security files of one fdp graph (builtin PKI-DH authentication, access control,
# AES-GCM): a CA, one identity per role, the governance document and the permissions document,
# both signed by the CA. Every process started with `--secure DIR` reads from DIR:
#   ca.pem                      identity and permissions CA (ca.key stays with the operator)
#   <role>.pem, <role>.key      the identity of each role: router actor learner sim ctl launcher
#   governance.p7s              every topic authenticated, access-controlled and encrypted;
#                               unauthenticated participants are refused
#   permissions.p7s             per role: what it may publish and subscribe (default: deny)
#   learner_signing.key / .pub  Ed25519 pair: fdp_learner --sign-key signs streamed parameter
#                               versions, actors and the router take only those (--learner-key)
#
#   deploy/security/make_pki.sh DIR [--days N]
# Keys are ECDSA P-256 (both vendors' PKI-DH take them). Re-running refuses to overwrite DIR.
set -euo pipefail
usage() { echo "usage: $0 DIR [--days N]" >&2; exit 2; }
[ $# -ge 1 ] || usage
dir=$1; shift
days=3650
while [ $# -gt 0 ]; do
  case $1 in
    --days) [ $# -ge 2 ] || usage; days=$2; shift 2 ;;
    *) usage ;;
  esac
done
[[ $days =~ ^[0-9]+$ ]] && [ "$days" -ge 1 ] || { echo "$0: --days must be a positive integer, got '$days'" >&2; exit 2; }
command -v openssl >/dev/null || { echo "$0: openssl not found (apt-get install openssl)" >&2; exit 1; }
if [ -e "$dir/ca.pem" ]; then echo "$0: $dir already holds a PKI (ca.pem); refusing to overwrite" >&2; exit 2; fi
mkdir -p "$dir"
tmp=$(mktemp -d "$dir/.make_pki.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

roles=(router actor learner sim ctl launcher)
# What each role publishes and subscribes (topic names without the graph's prefix; a prefix is
# matched by the leading '*'). This is the whole authorisation model of a graph: only the learner
# streams parameters, only ctl and the launcher send control, only actors announce and answer
# score requests, only workers publish episode results. Reading statistics and announcements is
# open to the learner and to clients (sim) too: a process monitors the graph it feeds, and Cyclone
# DDS takes one identity per domain and process, so a client cannot hold a second, ctl identity.
declare -A publish subscribe
publish[router]="fdp_action_reply fdp_score_request fdp_statistics"
subscribe[router]="fdp_action_request fdp_score_reply fdp_component_announcement fdp_parameter_chunk fdp_action_reply"
publish[actor]="fdp_score_reply fdp_component_announcement fdp_statistics"
subscribe[actor]="fdp_score_request fdp_control fdp_parameter_chunk"
publish[learner]="fdp_parameter_chunk fdp_statistics"
subscribe[learner]="fdp_control fdp_component_announcement"
publish[sim]="fdp_action_request fdp_episode_result fdp_statistics"
subscribe[sim]="fdp_action_reply fdp_episode_request fdp_statistics fdp_component_announcement"
publish[ctl]="fdp_control fdp_episode_request"
subscribe[ctl]="fdp_component_announcement fdp_statistics fdp_episode_result"
publish[launcher]="fdp_control"
subscribe[launcher]="fdp_statistics"

openssl ecparam -name prime256v1 -genkey -noout -out "$tmp/ca.key" 2>/dev/null
openssl req -x509 -new -key "$tmp/ca.key" -sha256 -days "$days" -subj "/O=fdp/CN=fdp-ca" \
  -out "$tmp/ca.pem" 2>/dev/null
for role in "${roles[@]}"; do
  openssl ecparam -name prime256v1 -genkey -noout -out "$tmp/$role.key" 2>/dev/null
  openssl req -new -key "$tmp/$role.key" -subj "/CN=fdp-$role" -out "$tmp/$role.csr" 2>/dev/null
  openssl x509 -req -in "$tmp/$role.csr" -CA "$tmp/ca.pem" -CAkey "$tmp/ca.key" \
    -CAcreateserial -days "$days" -sha256 -out "$tmp/$role.pem" 2>/dev/null
  rm -f "$tmp/$role.csr"
done
rm -f "$tmp/ca.srl"
# The learner's module-signing pair (fdp_learner --sign-key; actors and router --learner-key).
openssl genpkey -algorithm ed25519 -out "$tmp/learner_signing.key" 2>/dev/null
openssl pkey -in "$tmp/learner_signing.key" -pubout -out "$tmp/learner_signing.pub" 2>/dev/null

cat > "$tmp/governance.xml" <<XML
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
XML

topics() { for t in $1; do printf '            <topic>*%s</topic>\n' "$t"; done; }
not_before=$(date -u -d '-1 day' +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
XML
  for role in "${roles[@]}"; do
    cat <<XML
    <grant name="fdp_$role">
      <subject_name>CN=fdp-$role</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <publish>
          <topics>
$(topics "${publish[$role]}")
          </topics>
          <partitions><partition></partition><partition>*</partition></partitions>
        </publish>
        <subscribe>
          <topics>
$(topics "${subscribe[$role]}")
          </topics>
          <partitions><partition></partition><partition>*</partition></partitions>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
XML
  done
  cat <<XML
  </permissions>
</dds>
XML
} > "$tmp/permissions.xml"

for doc in governance permissions; do
  openssl smime -sign -in "$tmp/$doc.xml" -text -out "$tmp/$doc.p7s" \
    -signer "$tmp/ca.pem" -inkey "$tmp/ca.key" 2>/dev/null
done
chmod 600 "$tmp"/*.key
mv "$tmp"/* "$dir"/
echo "$0: wrote a CA, identities for ${roles[*]}, governance.p7s and permissions.p7s to $dir"
