"""airhockey_description: see package.xml for its role."""
