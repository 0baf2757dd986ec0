// SPDX-License-Identifier: GPL-3.0-or-later

// Command flamenco_goja runs a Flamenco job-type script under goja, the
// JavaScript engine Flamenco Manager embeds, with the stand-ins of
// ../flamenco_standins.js and a `path` object backed by Go's path package,
// and prints the compiled job as JSON:
//
//	flamenco_goja STANDINS.js JOB_TYPE.js SETTINGS_JSON
package main

import (
	"fmt"
	"os"
	"path"
	"strings"

	"github.com/dop251/goja"
)

func run(standins, jobType, settings string) (string, error) {
	vm := goja.New()
	p := vm.NewObject()
	for name, fn := range map[string]any{
		"join":     func(parts ...string) string { return path.Join(parts...) },
		"dirname":  path.Dir,
		"basename": path.Base,
		"stem":     func(p string) string { b := path.Base(p); return strings.TrimSuffix(b, path.Ext(b)) },
	} {
		if err := p.Set(name, fn); err != nil {
			return "", err
		}
	}
	if err := vm.Set("path", p); err != nil {
		return "", err
	}
	for _, file := range []string{standins, jobType} {
		src, err := os.ReadFile(file)
		if err != nil {
			return "", err
		}
		if _, err := vm.RunScript(file, string(src)); err != nil {
			return "", err
		}
	}
	report, ok := goja.AssertFunction(vm.Get("report"))
	if !ok {
		return "", fmt.Errorf("%s defines no report()", standins)
	}
	out, err := report(goja.Undefined(), vm.ToValue(settings))
	if err != nil {
		return "", err
	}
	return out.String(), nil
}

func main() {
	if len(os.Args) != 4 {
		fmt.Fprintln(os.Stderr, "usage: flamenco_goja STANDINS.js JOB_TYPE.js SETTINGS_JSON")
		os.Exit(2)
	}
	out, err := run(os.Args[1], os.Args[2], os.Args[3])
	if err != nil {
		fmt.Fprintln(os.Stderr, "flamenco_goja:", err)
		os.Exit(1)
	}
	fmt.Println(out)
}
