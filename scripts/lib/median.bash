# Sourced by the benchmark scripts.
# median: the median of the numbers on stdin, one per line; "never" when there are none.
# 1e300 stands for "never reached": the median of an even count is never when its upper middle is.
median() {
  sort -g | awk '{ v[NR] = $1 }
    END {
      if (NR == 0) print "never"
      else if (NR % 2) print v[(NR + 1) / 2]
      else if (v[NR / 2 + 1] >= 1e300) print 1e300
      else print (v[NR / 2] + v[NR / 2 + 1]) / 2
    }'
}
