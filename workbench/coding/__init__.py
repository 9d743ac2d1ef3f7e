"""Low-bit-rate FAP streams: the MPEG-4 FBA bitstream (predictive coding), live streaming."""
