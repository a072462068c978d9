"""FMUs: declaring a unit's variables once, generating its modelDescription.xml and C header,
building and packing it, checking built and third-party units before any importer sees them."""
