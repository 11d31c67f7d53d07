#!/bin/bash
# Run campaign configurations from a file, N at a time: bash research/vb/queue.sh FILE N
cd "$(dirname "$0")/../.."
FILE=$1; N=${2:-2}
while read -r line; do
  [ -z "$line" ] && continue
  while [ "$(jobs -r | wc -l)" -ge "$N" ]; do sleep 5; done
  label=$(echo $line | cut -d' ' -f1)
  (.venv/bin/python research/vb/campaign.py $line > research/vb/logs/$label.log 2>&1) &
done < "$FILE"
wait
