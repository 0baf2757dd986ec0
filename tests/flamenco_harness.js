// SPDX-License-Identifier: GPL-3.0-or-later
// Runs a Flamenco job-type script under Node.js with the stand-ins of
// flamenco_standins.js and prints the compiled job as JSON:
//   node flamenco_harness.js JOB_TYPE.js SETTINGS_JSON
"use strict";
const fs = require("fs");
const vm = require("vm");
const posix = require("path").posix;

const [script, settingsJson] = process.argv.slice(2);
const context = vm.createContext({
    path: {
        join: posix.join, dirname: posix.dirname, basename: posix.basename,
        stem: p => posix.parse(p).name,
    },
});
const standins = require("path").join(__dirname, "flamenco_standins.js");
vm.runInContext(fs.readFileSync(standins, "utf8"), context, { filename: standins });
vm.runInContext(fs.readFileSync(script, "utf8"), context, { filename: script });
console.log(vm.runInContext("report", context)(settingsJson));
