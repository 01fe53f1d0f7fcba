"""Streaming inference in bounded memory for models partitioned by one argument
(:mod:`pslc.stream.partition`, :mod:`pslc.stream.spill`, :mod:`pslc.stream.run`)."""
