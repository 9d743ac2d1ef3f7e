"""Speech: text -> timed phonemes (espeak-ng) -> visemes / Mandarin groups -> FAP stream."""
