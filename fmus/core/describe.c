/* Writes the FMI 2 or FMI 3 model description, or the variable table of the HTML
 * documentation, of the model it is linked with:  describe 2|3|html > file
 * One variable table (the model's C source) is thus the only statement of the interface. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "instance.h"

typedef struct {
    const char *name;
    int kg, m, s, rad;
} Unit;

static const Unit UNITS[] = {
    {"s", 0, 0, 1, 0},        {"m", 0, 1, 0, 0},         {"m/s", 0, 1, -1, 0},
    {"m/s2", 0, 1, -2, 0},    {"rad", 0, 0, 0, 1},       {"rad/s", 0, 0, -1, 1},
    {"kg", 1, 0, 0, 0},       {"kg.m2", 1, 2, 0, 0},     {"N.m", 1, 2, -2, 0},
    {"N.m/rad", 1, 2, -2, -1}, {"J", 1, 2, -2, 0},       {"N2.m2.s", 2, 4, -3, 0},
    {"1/s2", 0, 0, -2, 0},    {"1/m2", 0, -2, 0, 0},     {"s2/m2", 0, -2, 2, 0},
    {"m.s", 0, 1, 1, 0},      {"m2/s", 0, 2, -1, 0},     {"m2/s2", 0, 2, -2, 0},
    {"1/(N2.m2.s)", -2, -4, 3, 0}, {"1/(m2.s)", 0, -2, -1, 0}, {"s/m2", 0, -2, 1, 0},
    {"1/kg2", -2, 0, 0, 0},
};
#define N_UNITS ((int)(sizeof UNITS / sizeof UNITS[0]))

static void xml_text(const char *s) {
    for (; *s; s++) {
        switch (*s) {
        case '&': fputs("&amp;", stdout); break;
        case '<': fputs("&lt;", stdout); break;
        case '>': fputs("&gt;", stdout); break;
        case '"': fputs("&quot;", stdout); break;
        default: putchar(*s);
        }
    }
}

static int unit_used(const char *name) {
    for (int i = 0; i < model_n_refs(); i++)
        if (strcmp(model_var(i)->unit, name) == 0) return 1;
    return 0;
}

/* The table is one the core can describe: the core's time is the only independent
 * variable, the names are unique (a kernel's parameters share the table with the model's
 * own variables), and every unit is in UNITS. */
static int check_table(void) {
    for (int i = VR_FIRST; i < model_n_refs(); i++) {
        if (model_var(i)->causality == CAUS_INDEPENDENT) {
            fprintf(stderr, "describe: %s is declared independent: the core owns the independent "
                    "variable (time, value reference %d)\n", model_var(i)->name, VR_TIME);
            return 0;
        }
        for (int j = 0; j < i; j++) {
            if (strcmp(model_var(i)->name, model_var(j)->name) == 0) {
                fprintf(stderr, "describe: the name %s is used by value references %d and %d\n",
                        model_var(i)->name, j, i);
                return 0;
            }
        }
    }
    for (int i = 0; i < model_n_refs(); i++) {
        const char *u = model_var(i)->unit;
        int found = u[0] == '\0';
        for (int k = 0; k < N_UNITS && !found; k++) found = strcmp(UNITS[k].name, u) == 0;
        if (!found) {
            fprintf(stderr, "describe: unit '%s' of %s is not in the unit table\n", u, model_var(i)->name);
            return 0;
        }
    }
    return 1;
}

static void unit_definitions(void) {
    puts("  <UnitDefinitions>");
    for (int k = 0; k < N_UNITS; k++) {
        const Unit *u = &UNITS[k];
        if (!unit_used(u->name)) continue;
        printf("    <Unit name=\"%s\"><BaseUnit", u->name);
        if (u->kg) printf(" kg=\"%d\"", u->kg);
        if (u->m) printf(" m=\"%d\"", u->m);
        if (u->s) printf(" s=\"%d\"", u->s);
        if (u->rad) printf(" rad=\"%d\"", u->rad);
        puts("/></Unit>");
    }
    puts("  </UnitDefinitions>");
}

static const char *causality(Causality c) {
    switch (c) {
    case CAUS_INDEPENDENT: return "independent";
    case CAUS_PARAMETER: return "parameter";
    case CAUS_INPUT: return "input";
    case CAUS_OUTPUT: return "output";
    }
    return "?";
}

static const char *variability(Variability v) {
    switch (v) {
    case VAR_FIXED: return "fixed";
    case VAR_TUNABLE: return "tunable";
    case VAR_CONTINUOUS: return "continuous";
    }
    return "?";
}

/* attributes shared by FMI 2 <Real> and FMI 3 <Float64> */
static void value_attributes(const VarInfo *v) {
    if (v->unit[0]) printf(" unit=\"%s\"", v->unit);
    if (v->causality == CAUS_PARAMETER || v->causality == CAUS_INPUT) printf(" start=\"%.17g\"", v->start);
    if (v->min > -HUGE_VAL) printf(" min=\"%.17g\"", v->min);
    if (v->max < HUGE_VAL) printf(" max=\"%.17g\"", v->max);
}

static const char *initial(const VarInfo *v) {
    if (v->causality == CAUS_PARAMETER) return " initial=\"exact\"";
    if (v->causality == CAUS_OUTPUT) return " initial=\"calculated\"";
    return "";
}

static void header(const char *version, const char *token_attr) {
    puts("<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    printf("<fmiModelDescription fmiVersion=\"%s\" modelName=\"%s\" %s=\"%s\"\n", version,
           MODEL.name, token_attr, MODEL.token);
    printf("  description=\"");
    xml_text(MODEL.description);
    printf("\"\n  generationTool=\"synergistic-design fmus/core/describe.c\" variableNamingConvention=\"flat\"");
}

static void experiment(void) {
    printf("  <DefaultExperiment startTime=\"0\" stopTime=\"%.17g\" tolerance=\"%g\" stepSize=\"%.17g\"/>\n",
           MODEL.default_stop, MODEL.default_tolerance, MODEL.default_step);
}

/* every category an error can be logged with (instance.c: the core's, then the model's) */
static void log_categories(void) {
    puts("  <LogCategories>");
    for (int id = 0; inst_category(id); id++) {
        printf("    <Category name=\"%s\" description=\"", inst_category(id)->name);
        xml_text(inst_category(id)->description);
        puts("\"/>");
    }
    puts("    <Category name=\"logAll\" description=\"all messages\"/>");
    puts("  </LogCategories>");
}

static void fmi2(void) {
    header("2.0", "guid");
    puts(" numberOfEventIndicators=\"0\">");
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\""
           " canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"false\""
           " canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\"/>\n", MODEL.name);
    unit_definitions();
    log_categories();
    experiment();
    puts("  <ModelVariables>");
    for (int i = 0; i < model_n_refs(); i++) {
        const VarInfo *v = model_var(i);
        printf("    <!-- %d --><ScalarVariable name=\"%s\" valueReference=\"%d\" causality=\"%s\""
               " variability=\"%s\"%s description=\"", i + 1, v->name, i, causality(v->causality),
               variability(v->variability), initial(v));
        xml_text(v->description);
        printf("\"><Real");
        value_attributes(v);
        puts("/></ScalarVariable>");
    }
    puts("  </ModelVariables>");
    puts("  <ModelStructure>");
    puts("    <Outputs>");
    for (int i = 0; i < model_n_refs(); i++)
        if (model_var(i)->causality == CAUS_OUTPUT) printf("      <Unknown index=\"%d\"/>\n", i + 1);
    puts("    </Outputs>");
    puts("    <InitialUnknowns>");
    for (int i = 0; i < model_n_refs(); i++)
        if (model_var(i)->causality == CAUS_OUTPUT) printf("      <Unknown index=\"%d\"/>\n", i + 1);
    puts("    </InitialUnknowns>");
    puts("  </ModelStructure>");
    puts("</fmiModelDescription>");
}

static void fmi3(void) {
    header("3.0", "instantiationToken");
    puts(">");
    printf("  <CoSimulation modelIdentifier=\"%s\" canHandleVariableCommunicationStepSize=\"true\""
           " canGetAndSetFMUState=\"false\" canSerializeFMUState=\"false\""
           " providesDirectionalDerivatives=\"false\" providesAdjointDerivatives=\"false\""
           " hasEventMode=\"false\"/>\n", MODEL.name);
    unit_definitions();
    log_categories();
    experiment();
    puts("  <ModelVariables>");
    for (int i = 0; i < model_n_refs(); i++) {
        const VarInfo *v = model_var(i);
        printf("    <Float64 name=\"%s\" valueReference=\"%d\" causality=\"%s\" variability=\"%s\"%s"
               " description=\"", v->name, i, causality(v->causality), variability(v->variability),
               initial(v));
        xml_text(v->description);
        printf("\"");
        value_attributes(v);
        puts("/>");
    }
    puts("  </ModelVariables>");
    puts("  <ModelStructure>");
    for (int i = 0; i < model_n_refs(); i++)
        if (model_var(i)->causality == CAUS_OUTPUT) printf("    <Output valueReference=\"%d\"/>\n", i);
    for (int i = 0; i < model_n_refs(); i++)
        if (model_var(i)->causality == CAUS_OUTPUT) printf("    <InitialUnknown valueReference=\"%d\"/>\n", i);
    puts("  </ModelStructure>");
    puts("</fmiModelDescription>");
}

/* the variable table as HTML rows, for documentation/index.html */
static void html(void) {
    puts("<table>\n<tr><th>name</th><th>causality</th><th>variability</th><th>start</th>"
         "<th>range</th><th>unit</th><th>description</th></tr>");
    for (int i = VR_FIRST; i < model_n_refs(); i++) { /* the model's variables, not time */
        const VarInfo *v = model_var(i);
        printf("<tr><td><code>%s</code></td><td>%s</td><td>%s</td><td>", v->name,
               causality(v->causality), variability(v->variability));
        if (v->causality == CAUS_PARAMETER || v->causality == CAUS_INPUT) printf("%.10g", v->start);
        printf("</td><td>");
        if (v->min > -HUGE_VAL || v->max < HUGE_VAL) {
            if (v->min > -HUGE_VAL) printf("%g", v->min); else printf("-&infin;");
            printf(" &hellip; ");
            if (v->max < HUGE_VAL) printf("%g", v->max); else printf("&infin;");
        }
        printf("</td><td>%s</td><td>", v->unit);
        xml_text(v->description);
        puts("</td></tr>");
    }
    puts("</table>");
    /* every error is logged under one of these (the model description's <LogCategories>) */
    puts("<h2>Log categories of errors</h2>\n<table>\n<tr><th>category</th><th>cause</th></tr>");
    for (int id = 0; inst_category(id); id++) {
        printf("<tr><td class=\"category\"><code>%s</code></td><td>", inst_category(id)->name);
        xml_text(inst_category(id)->description);
        puts("</td></tr>");
    }
    puts("</table>");
}

int main(int argc, char **argv) {
    if (argc != 2 || !check_table()) {
        fprintf(stderr, "usage: describe 2|3|html\n");
        return 2;
    }
    if (strcmp(argv[1], "2") == 0) fmi2();
    else if (strcmp(argv[1], "3") == 0) fmi3();
    else if (strcmp(argv[1], "html") == 0) html();
    else {
        fprintf(stderr, "usage: describe 2|3|html\n");
        return 2;
    }
    return 0;
}
