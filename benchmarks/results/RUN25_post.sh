#!/bin/sh
# After RUN25_mbm.sh: the table of the complete sets (mbm_full3_table.md) and results.json gzipped (the bench's
# readers read results.json.gz).
R=benchmarks/results
.venv/bin/python benchmarks/mbm_table.py $R/mbm_full3_panda $R/mbm_full3_ur5 > $R/mbm_full3_table.md
for robot in panda ur5; do gzip -f $R/mbm_full3_$robot/results.json; done
