// Runs the Khronos glTF-Validator on one .glb/.gltf file and prints a one-line JSON summary:
// {"errors":N,"warnings":N,"infos":N,"hints":N,"messages":[...errors and warnings...]}.
// Exit status 0 only when there are no errors and no warnings.
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const file = process.argv[2];
if (!file) {
  console.error('usage: node validate.mjs FILE.glb|FILE.gltf');
  process.exit(2);
}
const dir = path.dirname(file);
const report = await validator.validateBytes(new Uint8Array(await readFile(file)), {
  uri: path.basename(file),
  maxIssues: 0,
  externalResourceFunction: async (uri) =>
    new Uint8Array(await readFile(path.join(dir, decodeURIComponent(uri)))),
});
const issues = report.issues;
const summary = {
  errors: issues.numErrors,
  warnings: issues.numWarnings,
  infos: issues.numInfos,
  hints: issues.numHints,
  messages: issues.messages.filter((m) => m.severity <= 1).slice(0, 20),
};
console.log(JSON.stringify(summary));
process.exit(issues.numErrors === 0 && issues.numWarnings === 0 ? 0 : 1);
