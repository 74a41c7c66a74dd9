//! `modelDescription.xml` (FMI 2.0 and 3.0), the FMU's `documentation/index.html` and
//! the Markdown variable table of `docs/fmu.md`, all generated from the tables in
//! [`crate::vars`].

use crate::vars::{Causality, Kind, ModelKind, Table, Var, LOG_CATEGORIES, UNITS};

/// XML-escapes text for attributes.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A start value as XML text for the variable's type.
pub fn start_text(v: &Var) -> String {
    match v.group.kind {
        Kind::Real => format!("{:?}", v.start),
        Kind::Integer => format!("{}", v.start as i64),
        Kind::Boolean => (if v.start != 0.0 { "true" } else { "false" }).to_string(),
    }
}

fn variability(v: &Var) -> &'static str {
    match v.group.causality {
        Causality::Parameter => "fixed",
        _ => match v.group.kind {
            Kind::Real => "continuous",
            _ => "discrete",
        },
    }
}

fn units_xml(table: &Table, extra: &[&str], out: &mut String) {
    let used: Vec<&(&str, [i32; 4])> = UNITS
        .iter()
        .filter(|(u, _)| table.vars.iter().any(|v| v.group.unit == *u) || extra.contains(u))
        .collect();
    if used.is_empty() {
        return;
    }
    out.push_str("  <UnitDefinitions>\n");
    for (name, exps) in used {
        let mut attrs = String::new();
        for (k, e) in ["kg", "m", "s", "rad"].iter().zip(exps) {
            if *e != 0 {
                attrs.push_str(&format!(" {k}=\"{e}\""));
            }
        }
        let display = match display_unit(name) {
            Some(d) => format!(
                "      <DisplayUnit name=\"{d}\" factor=\"{:?}\"/>\n",
                180.0 / std::f64::consts::PI
            ),
            None => String::new(),
        };
        out.push_str(&format!(
            "    <Unit name=\"{}\">\n      <BaseUnit{attrs}/>\n{display}    </Unit>\n",
            xml_escape(name)
        ));
    }
    out.push_str("  </UnitDefinitions>\n");
}

/// The display unit of angles and angular rates (degrees), None for other units.
pub fn display_unit(unit: &str) -> Option<&'static str> {
    match unit {
        "rad" => Some("deg"),
        "rad/s" => Some("deg/s"),
        _ => None,
    }
}

/// The enumeration type name of a choice parameter (`thrust_line` -> `ThrustLine`).
pub fn type_name(base: &str) -> String {
    base.split('_')
        .map(|w| {
            let mut c = w.chars();
            match c.next() {
                Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

/// The choice parameters of a table (one group each, in table order).
fn choices(kind: ModelKind) -> impl Iterator<Item = &'static crate::vars::Group> {
    kind.groups().iter().filter(|g| !g.items.is_empty())
}

/// `TypeDefinitions` with one enumeration type per choice parameter.
fn types_xml(kind: ModelKind, fmi3: bool, out: &mut String) {
    if choices(kind).next().is_none() {
        return;
    }
    out.push_str("  <TypeDefinitions>\n");
    for g in choices(kind) {
        let name = type_name(g.base);
        if fmi3 {
            out.push_str(&format!("    <EnumerationType name=\"{name}\">\n"));
        } else {
            out.push_str(&format!(
                "    <SimpleType name=\"{name}\">\n      <Enumeration>\n"
            ));
        }
        let pad = if fmi3 { "      " } else { "        " };
        for (i, item) in g.items.iter().enumerate() {
            out.push_str(&format!(
                "{pad}<Item name=\"{}\" value=\"{}\"/>\n",
                xml_escape(item),
                i + 1
            ));
        }
        if fmi3 {
            out.push_str("    </EnumerationType>\n");
        } else {
            out.push_str("      </Enumeration>\n    </SimpleType>\n");
        }
    }
    out.push_str("  </TypeDefinitions>\n");
}

/// The `min`/`max` (and for angles `displayUnit`) attributes of a variable.
fn range_attrs(v: &Var) -> String {
    let g = v.group;
    let num = |x: f64| match g.kind {
        Kind::Integer => format!("{}", x as i64),
        _ => format!("{x:?}"),
    };
    let mut out = String::new();
    if g.kind == Kind::Real {
        if let Some(d) = display_unit(g.unit) {
            out.push_str(&format!(" displayUnit=\"{d}\""));
        }
    }
    if g.items.is_empty() {
        if let Some(m) = g.min {
            out.push_str(&format!(" min=\"{}\"", num(m)));
        }
        if let Some(m) = g.max {
            out.push_str(&format!(" max=\"{}\"", num(m)));
        }
    }
    out
}

fn categories_xml(out: &mut String) {
    out.push_str("  <LogCategories>\n");
    for (name, desc) in LOG_CATEGORIES {
        out.push_str(&format!(
            "    <Category name=\"{name}\" description=\"{}\"/>\n",
            xml_escape(desc)
        ));
    }
    out.push_str("  </LogCategories>\n");
}

/// The scalars an output depends on (`out_deps` or `init_deps`), by value reference.
fn deps(table: &Table, bases: &[&str]) -> Vec<u32> {
    table.vrs_of(bases)
}

fn join(v: &[u32]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

fn header(kind: ModelKind) -> String {
    format!(
        "modelName=\"{}\"\n  description=\"{}\"\n  generationTool=\"uamkit-fmu {}\"\n  variableNamingConvention=\"structured\"",
        kind.model_identifier(),
        xml_escape(kind.description()),
        env!("CARGO_PKG_VERSION")
    )
}

fn default_experiment(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Plant | ModelKind::Controller | ModelKind::Reference => {
            "  <DefaultExperiment startTime=\"0.0\" stopTime=\"50.0\" stepSize=\"0.001\"/>\n"
        }
        ModelKind::Trivial => {
            "  <DefaultExperiment startTime=\"0.0\" stopTime=\"1.0\" stepSize=\"0.001\"/>\n"
        }
    }
}

/// The `fmiVersion` of a version, the capability attributes of its `<ModelExchange>` and
/// `<CoSimulation>` elements (after `modelIdentifier`) and whether its types take FMI 3's
/// names.
struct Version {
    number: &'static str,
    me: &'static str,
    cs: &'static str,
    fmi3: bool,
}

/// FMI 2.0's [`Version`].
const FMI2: Version = Version {
    number: "2.0",
    me: "    needsExecutionTool=\"false\"\n    completedIntegratorStepNotNeeded=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    providesDirectionalDerivative=\"false\"/>\n",
    cs: "    needsExecutionTool=\"false\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    canInterpolateInputs=\"false\"\n    maxOutputDerivativeOrder=\"0\"\n    canRunAsynchronuously=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    providesDirectionalDerivative=\"false\"/>\n",
    fmi3: false,
};

/// FMI 3.0's [`Version`].
const FMI3: Version = Version {
    number: "3.0",
    me: "    needsExecutionTool=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canGetAndSetFMUState=\"true\"\n    canSerializeFMUState=\"true\"\n    providesDirectionalDerivatives=\"false\"\n    providesAdjointDerivatives=\"false\"\n    providesPerElementDependencies=\"false\"\n    needsCompletedIntegratorStep=\"true\"\n    providesEvaluateDiscreteStates=\"false\"/>\n",
    cs: "    needsExecutionTool=\"false\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canGetAndSetFMUState=\"true\"\n    canSerializeFMUState=\"true\"\n    providesDirectionalDerivatives=\"false\"\n    providesAdjointDerivatives=\"false\"\n    providesPerElementDependencies=\"false\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    maxOutputDerivativeOrder=\"0\"\n    providesIntermediateUpdate=\"false\"\n    mightReturnEarlyFromDoStep=\"false\"\n    canReturnEarlyAfterIntermediateUpdate=\"false\"\n    hasEventMode=\"false\"\n    providesEvaluateDiscreteStates=\"false\"/>\n",
    fmi3: true,
};

/// `modelDescription.xml` up to the opening of `<ModelVariables>`, the same in both
/// versions but for `version`'s attributes and type names and the root's `identity`
/// attributes (the token): the root element, `<ModelExchange>` (the plant only),
/// `<CoSimulation>`, the units (with the derivatives' units), the types, the log
/// categories and the default experiment. Returns it with the Model Exchange derivatives.
fn head_to_variables(
    kind: ModelKind,
    version: Version,
    identity: &str,
) -> (String, Vec<crate::me::Derivative>) {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str(&format!(
        "<fmiModelDescription\n  fmiVersion=\"{}\"\n  {}\n  {identity}>\n",
        version.number,
        header(kind)
    ));
    let id = kind.model_identifier();
    if kind == ModelKind::Plant {
        out.push_str(&format!(
            "  <ModelExchange\n    modelIdentifier=\"{id}\"\n{}",
            version.me
        ));
    }
    out.push_str(&format!(
        "  <CoSimulation\n    modelIdentifier=\"{id}\"\n{}",
        version.cs
    ));
    let table = kind.table();
    let derivatives = crate::me::derivatives(kind);
    let extra: Vec<&str> = derivatives.iter().map(|d| d.unit.as_str()).collect();
    units_xml(table, &extra, &mut out);
    types_xml(kind, version.fmi3, &mut out);
    categories_xml(&mut out);
    out.push_str(default_experiment(kind));
    out.push_str("  <ModelVariables>\n");
    (out, derivatives)
}

/// The attributes of `v`'s variable element, the same in both versions: `name`,
/// `valueReference`, `description`, `causality`, `variability` and `initial` (none for
/// an input or a local).
fn variable_attrs(v: &Var, out: &mut String) {
    let g = v.group;
    out.push_str(&format!(
        " name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        xml_escape(&v.name),
        v.vr,
        xml_escape(g.description),
        g.causality.as_str(),
        variability(v)
    ));
    out.push_str(match g.causality {
        Causality::Parameter => " initial=\"exact\"",
        Causality::Output => " initial=\"calculated\"",
        _ => "",
    });
}

/// The value attributes of `v`'s type element, the same in both versions:
/// `declaredType` (an enumeration), `unit`, the range and `start`.
fn value_attrs(v: &Var, out: &mut String) {
    let g = v.group;
    if !g.items.is_empty() {
        out.push_str(&format!(" declaredType=\"{}\"", type_name(g.base)));
    }
    if !g.unit.is_empty() {
        out.push_str(&format!(" unit=\"{}\"", xml_escape(g.unit)));
    }
    out.push_str(&range_attrs(v));
    if !g.start.is_empty() {
        out.push_str(&format!(" start=\"{}\"", start_text(v)));
    }
}

/// The opening of an FMI 2 computed local `Real` (a derivative or an event indicator of
/// Model Exchange) up to its `<Real` element's attributes.
fn open_local_real_fmi2(vr: u32, name: &str, description: &str, out: &mut String) {
    out.push_str(&format!(
        "    <!-- index {} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"local\" variability=\"continuous\" initial=\"calculated\">\n      <Real",
        vr + 1,
        xml_escape(name),
        xml_escape(description),
    ));
}

/// `modelDescription.xml` for FMI 2.0 Co-Simulation.
pub fn model_description_fmi2(kind: ModelKind) -> String {
    let table = kind.table();
    let identity = format!(
        "guid=\"{}\"\n  numberOfEventIndicators=\"{}\"",
        table.token,
        crate::me::indicators(kind).len()
    );
    let (mut out, derivatives) = head_to_variables(kind, FMI2, &identity);
    for v in &table.vars {
        let g = v.group;
        out.push_str(&format!(
            "    <!-- index {} -->\n    <ScalarVariable",
            v.vr + 1
        ));
        variable_attrs(v, &mut out);
        out.push_str(">\n      <");
        out.push_str(match g.kind {
            Kind::Real => "Real",
            Kind::Integer if !g.items.is_empty() => "Enumeration",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
        });
        value_attrs(v, &mut out);
        out.push_str("/>\n    </ScalarVariable>\n");
    }
    for d in &derivatives {
        open_local_real_fmi2(d.vr, &d.name, &d.description, &mut out);
        if !d.unit.is_empty() {
            out.push_str(&format!(" unit=\"{}\"", xml_escape(&d.unit)));
        }
        out.push_str(&format!(
            " derivative=\"{}\"/>\n    </ScalarVariable>\n",
            d.state_vr + 1
        ));
    }
    for z in crate::me::indicators(kind) {
        open_local_real_fmi2(z.vr, &z.name, &z.description, &mut out);
        out.push_str(" unit=\"N\"/>\n    </ScalarVariable>\n");
    }
    out.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    // FMI 2 refers to variables by their 1-based index in ModelVariables (= vr + 1).
    let index = |vrs: Vec<u32>| -> Vec<u32> { vrs.into_iter().map(|x| x + 1).collect() };
    for v in outputs(table) {
        let d = index(deps(table, v.group.out_deps));
        structure_entry(&mut out, "      <Unknown index", v.vr + 1, &d);
    }
    out.push_str("    </Outputs>\n");
    if !derivatives.is_empty() {
        out.push_str("    <Derivatives>\n");
        for d in &derivatives {
            let deps = index(d.dependencies.clone());
            structure_entry(&mut out, "      <Unknown index", d.vr + 1, &deps);
        }
        out.push_str("    </Derivatives>\n");
    }
    out.push_str("    <InitialUnknowns>\n");
    for v in outputs(table) {
        let d = index(deps(table, v.group.init_deps));
        structure_entry(&mut out, "      <Unknown index", v.vr + 1, &d);
    }
    // The derivatives' initial values depend on the start state, the inputs and most
    // parameters: no `dependencies` attribute (= on every known).
    for d in &derivatives {
        out.push_str(&format!("      <Unknown index=\"{}\"/>\n", d.vr + 1));
    }
    out.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    out
}

/// One entry of `<ModelStructure>`: `element` (the tag and the attribute that names the
/// variable, `    <Output valueReference`) `= reference`, and its `dependencies`.
fn structure_entry(out: &mut String, element: &str, reference: u32, dependencies: &[u32]) {
    out.push_str(&format!(
        "{element}=\"{reference}\" dependencies=\"{}\"/>\n",
        join(dependencies)
    ));
}

fn outputs(table: &Table) -> impl Iterator<Item = &Var> {
    table
        .vars
        .iter()
        .filter(|v| v.group.causality == Causality::Output)
}

/// `modelDescription.xml` for FMI 3.0 Co-Simulation.
pub fn model_description_fmi3(kind: ModelKind) -> String {
    let table = kind.table();
    let identity = format!("instantiationToken=\"{}\"", table.token);
    let (mut out, derivatives) = head_to_variables(kind, FMI3, &identity);
    for v in &table.vars {
        let g = v.group;
        let tag = match g.kind {
            Kind::Real => "Float64",
            Kind::Integer if !g.items.is_empty() => "Enumeration",
            Kind::Integer => "Int64",
            Kind::Boolean => "Boolean",
        };
        out.push_str(&format!("    <{tag}"));
        variable_attrs(v, &mut out);
        value_attrs(v, &mut out);
        out.push_str("/>\n");
    }
    for d in &derivatives {
        out.push_str(&format!(
            "    <Float64 name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"local\" variability=\"continuous\" initial=\"calculated\" unit=\"{}\" derivative=\"{}\"/>\n",
            xml_escape(&d.name),
            d.vr,
            xml_escape(&d.description),
            xml_escape(&d.unit),
            d.state_vr
        ));
    }
    for z in crate::me::indicators(kind) {
        out.push_str(&format!(
            "    <Float64 name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"local\" variability=\"continuous\" initial=\"calculated\" unit=\"N\"/>\n",
            xml_escape(&z.name),
            z.vr,
            xml_escape(&z.description),
        ));
    }
    out.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    for v in outputs(table) {
        let d = deps(table, v.group.out_deps);
        structure_entry(&mut out, "    <Output valueReference", v.vr, &d);
    }
    for d in &derivatives {
        let element = "    <ContinuousStateDerivative valueReference";
        structure_entry(&mut out, element, d.vr, &d.dependencies);
    }
    for v in outputs(table) {
        let d = deps(table, v.group.init_deps);
        structure_entry(&mut out, "    <InitialUnknown valueReference", v.vr, &d);
    }
    // (on every known, as in FMI 2)
    for d in &derivatives {
        out.push_str(&format!(
            "    <InitialUnknown valueReference=\"{}\"/>\n",
            d.vr
        ));
    }
    for z in crate::me::indicators(kind) {
        let element = "    <EventIndicator valueReference";
        structure_entry(&mut out, element, z.vr, &z.dependencies);
    }
    out.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    out
}

/// `modelDescription.xml` for FMI version 2 or 3.
pub fn model_description(fmi_version: u32, kind: ModelKind) -> Option<String> {
    match fmi_version {
        2 => Some(model_description_fmi2(kind)),
        3 => Some(model_description_fmi3(kind)),
        _ => None,
    }
}

/// The Markdown variable table of a model (one row per group), as in `docs/fmu.md`.
pub fn markdown_table(kind: ModelKind) -> String {
    let table = kind.table();
    let mut out = String::from(
        "| name | value references | type | causality | unit | start | range | description |\n|---|---|---|---|---|---|---|---|\n",
    );
    for g in kind.groups() {
        let vars: Vec<&Var> = table
            .vars
            .iter()
            .filter(|v| std::ptr::eq(v.group, g))
            .collect();
        let name = if g.len == 0 {
            g.base.to_string()
        } else {
            format!("{}[1..{}]", g.base, g.len)
        };
        let vrs = if vars.len() == 1 {
            vars[0].vr.to_string()
        } else {
            format!("{}–{}", vars[0].vr, vars[vars.len() - 1].vr)
        };
        let start = if g.start.is_empty() {
            String::new()
        } else {
            let s: Vec<String> = vars.iter().map(|v| start_text(v)).collect();
            if s.iter().all(|x| *x == s[0]) {
                s[0].clone()
            } else {
                s.join(", ")
            }
        };
        let ty = match g.kind {
            Kind::Real => "Real/Float64",
            Kind::Integer if !g.items.is_empty() => "Enumeration",
            Kind::Integer => "Integer/Int64",
            Kind::Boolean => "Boolean",
        };
        let num = |x: f64| format!("{x:?}");
        let range = if !g.items.is_empty() {
            g.items
                .iter()
                .enumerate()
                .map(|(i, n)| format!("{} = {n}", i + 1))
                .collect::<Vec<_>>()
                .join(", ")
        } else if let Some(spec) = g.gain.filter(|_| g.kind == Kind::Real) {
            // A controller gain: its catalogue rule, exclusive ends as `(`, `)`.
            match (spec.rule.min(), spec.rule.max()) {
                (Some(a), Some(b)) => format!(
                    "{}{}, {}{}",
                    if a.exclusive { "(" } else { "[" },
                    num(a.value),
                    num(b.value),
                    if b.exclusive { ")" } else { "]" }
                ),
                _ => String::new(),
            }
        } else {
            match (g.min, g.max) {
                (Some(a), Some(b)) => format!("[{}, {}]", num(a), num(b)),
                (Some(a), None) => format!("≥ {}", num(a)),
                (None, Some(b)) => format!("≤ {}", num(b)),
                (None, None) => String::new(),
            }
        };
        let unit = match display_unit(g.unit) {
            Some(d) if g.kind == Kind::Real => format!("{} (shown in {d})", g.unit),
            _ => g.unit.to_string(),
        };
        out.push_str(&format!(
            "| `{name}` | {vrs} | {ty} | {} | {unit} | {start} | {range} | {} |\n",
            g.causality.as_str(),
            g.description.replace('|', "\\|")
        ));
    }
    out
}

fn html_escape(s: &str) -> String {
    xml_escape(s)
}

/// `documentation/index.html` of the FMU.
pub fn documentation_html(fmi_version: u32, kind: ModelKind) -> String {
    let table = kind.table();
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\"><title>{id}</title></head>\n<body>\n<h1>{id} (FMI {fmi_version}.0 Co-Simulation)</h1>\n<p>{desc}</p>\n<p>Token: <code>{token}</code>. Generated by uamkit-fmu {ver}.</p>\n",
        id = kind.model_identifier(),
        desc = html_escape(kind.description()),
        token = table.token,
        ver = env!("CARGO_PKG_VERSION"),
    );
    out.push_str(match kind {
        ModelKind::Plant => "<p>Each communication step is integrated with fixed-step RK4 sub-steps of <code>internal_step</code> (a remainder becomes a final shorter sub-step; steps are split at <code>t_grasp</code>), inputs held over the step. If the state leaves the divergence bounds or becomes non-finite, doStep stops at the last good sub-step and returns Discard with the reason logged; the FMU then asks to terminate.</p>\n",
        ModelKind::Controller => "<p>The controller runs its outer update every <code>outer_period</code> and its inner update every <code>inner_period</code> (on the grid k&#183;inner_period from time 0). Outputs have direct feedthrough: reading them at a communication point evaluates the updates due at that time with the current inputs; inputs are held between communication points.</p>\n",
        ModelKind::Trivial => "<p>A tiny first-order system built with the same FMU code as the plant and the controllers, the reference for the per-step cost of a host: <code>y[i]</code> follows <code>u[((i - 1) mod 4) + 1]</code> with <code>dy/dt = (u - y)/tau</code>, advanced over each communication step by the exact solution for inputs held over the step (any step size, no internal steps). <code>y</code> starts at 0. A non-finite input makes doStep return Discard.</p>\n",
        ModelKind::Reference => "<p>The shipped position references of the core (paper, hover, circle, helix, figure eight, minimum-jerk waypoints), chosen by <code>trajectory</code>. The outputs at a communication point t are the reference and its analytic derivatives at t, exactly what the native closed loop samples; connect <code>X_d</code>, <code>V_d</code>, <code>A_d</code>, <code>yaw_d</code> to the controller FMU's inputs of the same names. No state, no inputs; any step size.</p>\n",
    });
    out.push_str("<table border=\"1\">\n<tr><th>name</th><th>vr</th><th>causality</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in &table.vars {
        let start = if v.group.start.is_empty() {
            String::new()
        } else {
            start_text(v)
        };
        out.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(&v.name),
            v.vr,
            v.group.causality.as_str(),
            html_escape(v.group.unit),
            start,
            html_escape(v.group.description)
        ));
    }
    out.push_str("</table>\n</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_mentions_every_variable_once() {
        for kind in ModelKind::ALL {
            for fmi in [2, 3] {
                let xml = model_description(fmi, kind).unwrap();
                for v in &kind.table().vars {
                    let needle = format!("name=\"{}\" valueReference=\"{}\"", v.name, v.vr);
                    assert_eq!(xml.matches(&needle).count(), 1, "{needle}");
                }
                assert!(xml.contains(&kind.table().token));
                assert!(xml.contains(kind.model_identifier()));
            }
        }
        assert!(model_description(1, ModelKind::Plant).is_none());
    }

    #[test]
    fn docs_table_matches_the_rust_table() {
        let doc = include_str!("../../docs/fmu.md");
        for kind in ModelKind::ALL {
            let t = markdown_table(kind);
            assert!(
                doc.contains(&t),
                "docs/fmu.md is out of date for the {} model: regenerate with \
                 `cargo run -p uamkit-fmu --bin uamkit-fmu-describe -- markdown {}`",
                kind.name(),
                kind.name()
            );
        }
    }
}
