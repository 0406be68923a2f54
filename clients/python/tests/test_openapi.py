"""The server's OpenAPI document is one that tools accept: openapi-spec-validator validates it as
OpenAPI 3.1 (every response described), the checker client generators run before they generate."""

import json
import urllib.request

from openapi_spec_validator import validate


def test_the_openapi_document_validates(server_url):
    with urllib.request.urlopen(f"{server_url}/v1/openapi.json") as r:
        doc = json.load(r)
    assert doc["openapi"].startswith("3.1")
    validate(doc)
