"""airhockey_policy: see package.xml for its role."""
