#!/bin/bash
# Fills the placeholders of a multi-host DDS profile template (one of
# deploy/dds/*-unicast.xml, fastdds-discovery-server*.xml) and writes the
# result to stdout:
#   @HOST_ADDRESS@    this host's address on the site network   (--address)
#   @SERVER_ADDRESS@  the Fast DDS discovery server's address   (--server)
#   @PEER_ADDRESS@    every line holding it is repeated once per peer (--peers)
#   render-profile.sh TEMPLATE [--address A] [--peers A,B,...] [--server A]
# Fails, naming it, when a placeholder the template uses has no value, when
# a value is not an IPv4 address, or when a placeholder would be left.
set -uo pipefail
usage() { sed -n '2,9p' "$0" >&2; exit 2; }
[ $# -ge 1 ] || usage
template=$1; shift
address="" peers="" server=""
while [ $# -gt 0 ]; do
  case "$1" in
    --address) address=${2-}; shift ;;
    --peers) peers=${2-}; shift ;;
    --server) server=${2-}; shift ;;
    -h|--help) usage ;;
    *) echo "render-profile.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
  shift
done
[ -r "$template" ] || { echo "render-profile.sh: cannot read template '$template'" >&2; exit 2; }

ipv4() {  # what, value
  local IFS=. o n=0
  for o in $2; do
    n=$((n + 1))
    [[ $o =~ ^[0-9]{1,3}$ ]] && [ "$o" -le 255 ] || n=99
  done
  [ "$n" -eq 4 ] && [[ $2 != *..* ]] && [[ $2 != .* ]] && [[ $2 != *. ]] && return 0
  echo "render-profile.sh: $1 '$2' is not an IPv4 address" >&2
  exit 2
}
need() {  # placeholder, option, value
  if sed -e '/<!--/,/-->/d' "$template" | grep -q "$1" && [ -z "$3" ]; then
    echo "render-profile.sh: $template uses $1: give $2" >&2
    exit 2
  fi
}
need @HOST_ADDRESS@ --address "$address"
need @SERVER_ADDRESS@ --server "$server"
need @PEER_ADDRESS@ --peers "$peers"
[ -z "$address" ] || ipv4 --address "$address"
[ -z "$server" ] || ipv4 --server "$server"
IFS=, read -r -a peer_list <<<"$peers"
for p in "${peer_list[@]}"; do ipv4 "--peers entry" "$p"; done

# Comments are copied as they are (they name the placeholders); only the
# XML outside them is filled.
in_comment=0
out=$(while IFS= read -r line || [ -n "$line" ]; do
  if [ $in_comment -eq 1 ] || [[ $line == *'<!--'* ]]; then
    in_comment=1
    [[ $line == *'-->'* ]] && in_comment=0
    printf '%s\n' "$line"
  elif [[ $line == *@PEER_ADDRESS@* ]]; then
    for p in "${peer_list[@]}"; do printf '%s\n' "${line//@PEER_ADDRESS@/$p}"; done
  else
    line=${line//@HOST_ADDRESS@/$address}
    printf '%s\n' "${line//@SERVER_ADDRESS@/$server}"
  fi
done <"$template")
left=$(printf '%s\n' "$out" | sed -e '/<!--/,/-->/d' | grep -o '@[A-Z_]*@' | sort -u | tr '\n' ' ')
if [ -n "$left" ]; then
  echo "render-profile.sh: $template: placeholder(s) left: $left" >&2
  exit 2
fi
printf '%s\n' "$out"
