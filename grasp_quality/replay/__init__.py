"""Re-evaluate recorded bags, or play them into a live node, and compare the answers."""
