// Validates an OpenAPI document (default: server/openapi.json) against the OpenAPI 3 schema.
// Exit 0: valid; 1: invalid (the errors are printed); 77: the validator is not installed.
import { fileURLToPath } from "node:url";
import path from "node:path";

const here = path.dirname(fileURLToPath(import.meta.url));
const file = process.argv[2] ?? path.join(here, "..", "..", "server", "openapi.json");

let Validator;
try {
  ({ Validator } = await import("@seriousme/openapi-schema-validator"));
} catch {
  console.error(`the validator is not installed: run 'npm ci --prefix ${here}' (scripts/setup.sh does)`);
  process.exit(77);
}
const validator = new Validator();
const res = await validator.validate(file);
if (!res.valid) {
  console.error(`${file}: not a valid OpenAPI ${validator.version ?? ""} document`);
  console.error(JSON.stringify(res.errors, null, 1));
  process.exit(1);
}
console.log(`${file}: valid OpenAPI ${validator.version} document`);
