"""Defaults shared by the campaign's parser (:mod:`.cli`, kept light) and its runner (:mod:`.execute`)."""

#: Seconds a campaign waits with no worker (to join, or after the last one left) before it stops: a Dask client
#: would wait for one forever, in silence.
WORKER_TIMEOUT = 60.0
