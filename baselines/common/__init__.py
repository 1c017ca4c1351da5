"""Parts the algorithms share: networks, replay, targets, the off-policy agent skeleton."""
